"""DCP log entries as RSP_log_ack and NTF_log carry them: the time (int64, s since the epoch), the
template id (uint8), then the template's values, each in its data type (a string: uint16 length and
its bytes); read back as text with the slave description's templates."""

from __future__ import annotations

import re
import struct

from .constants import FORMAT, DataType
from .description import LogTemplate

_PLACEHOLDER = re.compile(r"%(u?int(?:8|16|32|64)|float(?:32|64)|string|binary)")


def entries(data: bytes, templates: dict[int, LogTemplate]) -> list[str]:
    """The entries in `data`, oldest first, each its template's message with its values (an entry
    of an unknown template ends the reading: its length is not known)."""
    out, at = [], 0
    while at + 9 <= len(data):
        (template_id,) = struct.unpack_from("<B", data, at + 8)
        template = templates.get(template_id)
        if template is None:
            break
        at += 9
        values = []
        for kind in _PLACEHOLDER.findall(template.message):
            if kind in ("string", "binary"):
                (n,) = struct.unpack_from("<H", data, at)
                raw = data[at + 2 : at + 2 + n]
                values.append(raw.decode(errors="replace") if kind == "string" else raw.hex())
                at += 2 + n
            else:
                fmt = "<" + FORMAT[DataType[kind]]
                values.append(str(struct.unpack_from(fmt, data, at)[0]))
                at += struct.calcsize(fmt)
        pieces = iter(values)
        out.append(_PLACEHOLDER.sub(lambda m: next(pieces, "?"), template.message))
    return out
