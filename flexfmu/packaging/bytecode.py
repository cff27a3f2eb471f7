"""Byte-compiling the Python an FMU carries, so that no process compiles it again at start-up.

An FMU is unzipped into a fresh folder by most importers (fmpy, FMU-Manipulation-Toolbox, a C
host), so a .pyc that the interpreter would validate by the source's modification time is never
valid there: unzipping gives every file a new one. These .pyc files are validated by a hash of the
source instead (PEP 552): checked ones are re-compiled only if the source beside them was edited,
unchecked ones (for sources that are not shipped editable) are used as they are.
"""

from __future__ import annotations

import importlib.util
import marshal

_CHECKED, _HASH_BASED = 0b10, 0b01


def compiled(source: bytes, name: str, checked: bool = True) -> bytes:
    """The hash-based .pyc of `source`; `name` (a path relative to the FMU) appears in tracebacks
    until the importer sets the real path (it does, for modules loaded from source beside it)."""
    code = compile(source, name, "exec", dont_inherit=True)
    flags = _HASH_BASED | (_CHECKED if checked else 0)
    return (
        importlib.util.MAGIC_NUMBER
        + flags.to_bytes(4, "little")
        + importlib.util.source_hash(source)
        + marshal.dumps(code)
    )


def cached_name(path: str) -> str:
    """Where the interpreter looks for the .pyc of module file `path` ('a/b.py' -> 'a/__pycache__/b.<tag>.pyc')."""
    return importlib.util.cache_from_source(path)
