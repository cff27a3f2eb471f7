"""Neutralise a use-after-free at exit in pythonfmu 0.7.0's linux64 binary.

The binary holds its interpreter state in a static `std::shared_ptr`. At process exit (or dlclose)
the C++ runtime destroys that pointer, then the library's destructor function
`finalizePythonInterpreter` resets the same, already destroyed, pointer: it reads and decrements a
freed control block, and when the stale count reads 1 it frees the block again. Whether the heap is
corrupted depends on its layout (it reliably is once numpy.random has been used in the FMU, and the
host then aborts in `free(): corrupted unsorted chunks`). The static destructor alone releases the
state correctly, so `finalizePythonInterpreter` is made to return at once.
"""

from __future__ import annotations

import struct

SYMBOL = b"finalizePythonInterpreter"
ENDBR64 = bytes.fromhex("f30f1efa")
RET = b"\xc3"


class PatchError(Exception):
    """The binary is not laid out as expected; it is left unpatched."""


def _symbol_offset(elf: bytes, name: bytes) -> int:
    if elf[:4] != b"\x7fELF" or elf[4] != 2 or elf[5] != 1:
        raise PatchError("not a little-endian 64-bit ELF file")
    e_phoff, e_shoff = struct.unpack_from("<QQ", elf, 0x20)
    e_phentsize, e_phnum, e_shentsize, e_shnum = struct.unpack_from("<HHHH", elf, 0x36)
    sections = [struct.unpack_from("<IIQQQQIIQQ", elf, e_shoff + i * e_shentsize) for i in range(e_shnum)]
    dynsym = [s for s in sections if s[1] == 11]  # SHT_DYNSYM
    if not dynsym:
        raise PatchError("no dynamic symbol table")
    _, _, _, _, sym_off, sym_size, link, _, _, sym_entsize = dynsym[0]
    str_off = sections[link][4]
    address = None
    for i in range(sym_size // sym_entsize):
        st_name, _, _, _, st_value, _ = struct.unpack_from("<IBBHQQ", elf, sym_off + i * sym_entsize)
        end = elf.index(b"\0", str_off + st_name)
        if elf[str_off + st_name : end] == name:
            address = st_value
            break
    if not address:
        raise PatchError(f"symbol {name.decode()} not found")
    for i in range(e_phnum):
        p_type, _, p_offset, p_vaddr, _, p_filesz, _, _ = struct.unpack_from(
            "<IIQQQQQQ", elf, e_phoff + i * e_phentsize
        )
        if p_type == 1 and p_vaddr <= address < p_vaddr + p_filesz:  # PT_LOAD
            return address - p_vaddr + p_offset
    raise PatchError(f"symbol {name.decode()} lies in no loadable segment")


def patch_exit_finalizer(binary: bytes) -> bytes:
    """Return `binary` with `finalizePythonInterpreter` reduced to a plain return."""
    offset = _symbol_offset(binary, SYMBOL)
    head = binary[offset : offset + len(ENDBR64)]
    if head[:1] == RET:
        return binary  # already patched
    if head != ENDBR64:
        raise PatchError(f"{SYMBOL.decode()} does not start as pythonfmu 0.7.0's does ({head.hex()})")
    return binary[:offset] + RET + binary[offset + 1 :]


DT_RPATH, DT_RUNPATH = 15, 29


def runpaths(elf: bytes) -> list[tuple[int, bytes]]:
    """(file offset, value) of each DT_RPATH and DT_RUNPATH string of a 64-bit ELF shared object."""
    if elf[:4] != b"\x7fELF" or elf[4] != 2 or elf[5] != 1:
        raise PatchError("not a little-endian 64-bit ELF file")
    e_shoff = struct.unpack_from("<Q", elf, 0x28)[0]
    e_shentsize, e_shnum = struct.unpack_from("<HH", elf, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", elf, e_shoff + i * e_shentsize) for i in range(e_shnum)]
    found = []
    for _, sh_type, _, _, offset, size, link, _, _, entsize in sections:
        if sh_type != 6:  # SHT_DYNAMIC
            continue
        strtab = sections[link][4]
        for i in range(size // (entsize or 16)):
            tag, value = struct.unpack_from("<qQ", elf, offset + i * 16)
            if tag in (DT_RPATH, DT_RUNPATH):
                start = strtab + value
                found.append((start, elf[start : elf.index(b"\0", start)]))
    return found


def set_runpath(elf: bytes, path: bytes = b"$ORIGIN") -> bytes:
    """`elf` with every RPATH/RUNPATH replaced by `path` (written over the old string, which must be
    at least as long; the rest is zero-filled). A file with none is returned as it is."""
    out = bytearray(elf)
    for start, old in runpaths(elf):
        if len(path) > len(old):
            raise PatchError(f"RUNPATH {old.decode()!r} is shorter than {path.decode()!r}")
        out[start : start + len(old)] = path + b"\0" * (len(old) - len(path))
    return bytes(out)
