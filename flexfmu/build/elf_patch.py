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
        if elf[str_off + st_name:end] == name:
            address = st_value
            break
    if not address:
        raise PatchError(f"symbol {name.decode()} not found")
    for i in range(e_phnum):
        p_type, _, p_offset, p_vaddr, _, p_filesz, _, _ = struct.unpack_from("<IIQQQQQQ", elf, e_phoff + i * e_phentsize)
        if p_type == 1 and p_vaddr <= address < p_vaddr + p_filesz:  # PT_LOAD
            return address - p_vaddr + p_offset
    raise PatchError(f"symbol {name.decode()} lies in no loadable segment")


def patch_exit_finalizer(binary: bytes) -> bytes:
    """Return `binary` with `finalizePythonInterpreter` reduced to a plain return."""
    offset = _symbol_offset(binary, SYMBOL)
    head = binary[offset:offset + len(ENDBR64)]
    if head[:1] == RET:
        return binary  # already patched
    if head != ENDBR64:
        raise PatchError(f"{SYMBOL.decode()} does not start as pythonfmu 0.7.0's does ({head.hex()})")
    return binary[:offset] + RET + binary[offset + 1:]
