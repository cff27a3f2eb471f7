"""DCP log entries as RSP_log_ack and NTF_log carry them: the time (int64, s since the epoch), the
template id (uint8), then the template's values, each in its data type (a string: uint16 length and
its bytes); read back as text with the slave description's templates."""

from __future__ import annotations

import re
import struct

from .constants import FORMAT, DataType, Error
from .description import LogTemplate

# the log of flexfmu's slaves, as DCP log entries (server.describe declares them): one category,
# its errors and its information, each a string; kept for INF_log where CFG_logging asked for them
LOG_CATEGORY, LOG_ERROR, LOG_INFO = 1, 1, 2
KEPT = 64  # log entries kept for INF_log at most (the oldest go first)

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


class SlaveLog:
    """What a slave logs for its master, as CFG_logging asked: per category a mode (0 none, 1 on
    request, 2 on notification: DCPLib's numbering) and the least severe level logged; the entries
    kept for INF_log (at most KEPT, the oldest go first)."""

    def __init__(self, categories: object) -> None:
        self._categories = categories
        self._levels: dict[int, tuple[int, int]] = {}  # category -> (mode, least severe level logged)
        self._entries: list[bytes] = []

    def configure(self, category: int, level: int, mode: int) -> Error:
        """CFG_logging's values taken, or the error to answer."""
        if category not in self._categories:  # type: ignore[operator]
            return Error.INVALID_LOG_CATEGORY
        if level > 4:
            return Error.INVALID_LOG_LEVEL
        if mode > 2:
            return Error.INVALID_LOG_MODE
        self._levels[category] = (mode, level if mode else -1)
        return Error.NONE

    def record(self, text: str, error: bool, now: int, notify: bool) -> tuple[int, bytes] | None:
        """Log `text` (an error, or information) at wall time `now`: kept for INF_log, or, in
        notification mode with a master to tell (`notify`), (template id, NTF_log payload) to send."""
        mode, least = self._levels.get(LOG_CATEGORY, (0, -1))
        if least < (1 if error else 3):
            return None
        raw, template = text.encode()[:1000], LOG_ERROR if error else LOG_INFO
        if mode == 2 and notify:
            return template, struct.pack("<H", len(raw)) + raw
        self._entries = [*self._entries[-(KEPT - 1) :], struct.pack("<qBH", now, template, len(raw)) + raw]
        return None

    def take(self, most: int) -> bytes:
        """The oldest `most` entries kept, as RSP_log_ack carries them; they are no longer kept."""
        taken, self._entries = self._entries[:most], self._entries[most:]
        return b"".join(taken)
