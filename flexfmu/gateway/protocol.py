"""The UDP datagram layout between a `UdpGateway` FMU and a device (real hardware or `flexfmu device`).

Every datagram is little-endian:

    magic   4 bytes   b"FXG1"
    kind    uint8     1 INIT, 2 OUTPUTS, 3 STEP, 4 REPLY, 5 ERROR, 6 SAVE, 7 RESTORE
    seq     uint32    sequence number; a reply carries the number of its request
    time    float64   s: the instant of OUTPUTS, the start of a STEP
    value   float64   the step size of a STEP; the state token of a RESTORE (0 otherwise)
    count   uint16    number of float64 values that follow
    values  float64[count]

INIT carries UTF-8 text instead of values (count is its length in bytes): the device parameters
"name=value;...", then on a second line the device inputs that the values of OUTPUTS and STEP stand
for, and on a third the device outputs wanted in REPLY, each comma-separated (empty: the device's
own order). OUTPUTS carries the inputs at `time` and asks for the outputs then; STEP carries
the inputs held over [time, time + value] and asks the device to advance. REPLY carries the outputs
(after INIT and STEP: those at the new instant; after SAVE: the state token); ERROR carries a UTF-8
message. SAVE asks the device to keep its state and name it; RESTORE(token) returns to it.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

MAGIC = b"FXG1"
INIT, OUTPUTS, STEP, REPLY, ERROR, SAVE, RESTORE = 1, 2, 3, 4, 5, 6, 7
_HEAD = struct.Struct("<4sBIddH")


@dataclass(frozen=True)
class Datagram:
    kind: int
    seq: int
    time: float = 0.0
    value: float = 0.0
    values: tuple[float, ...] = ()
    text: str = ""

    def encode(self) -> bytes:
        if self.kind in (INIT, ERROR):
            body = self.text.encode()
            return _HEAD.pack(MAGIC, self.kind, self.seq, self.time, self.value, len(body)) + body
        return _HEAD.pack(MAGIC, self.kind, self.seq, self.time, self.value, len(self.values)) + \
            struct.pack(f"<{len(self.values)}d", *self.values)


def decode(data: bytes) -> Datagram:
    if len(data) < _HEAD.size:
        raise ValueError(f"datagram of {len(data)} bytes is shorter than the {_HEAD.size}-byte header")
    magic, kind, seq, time, value, count = _HEAD.unpack_from(data)
    if magic != MAGIC:
        raise ValueError(f"datagram magic {magic!r} is not {MAGIC!r}")
    body = data[_HEAD.size:]
    if kind in (INIT, ERROR):
        return Datagram(kind, seq, time, value, text=body[:count].decode("utf-8", "replace"))
    if len(body) < 8 * count:
        raise ValueError(f"datagram announces {count} values but carries {len(body) // 8}")
    return Datagram(kind, seq, time, value, struct.unpack_from(f"<{count}d", body))
