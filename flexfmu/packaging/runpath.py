"""The RPATH/RUNPATH of an ELF shared object, read and rewritten in place: a portable FMU's native
libraries find each other through `$ORIGIN` (portable.py)."""

from __future__ import annotations

import struct


class PatchError(Exception):
    """The binary is not laid out as expected; it is left unpatched."""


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
