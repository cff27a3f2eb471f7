"""The UDP datagram layout between a `UdpGateway` FMU and a device (real hardware or `flexfmu device`).

Every datagram is little-endian:

    magic   4 bytes   b"FXG2"
    kind    uint8     1 INIT, 2 OUTPUTS, 3 STEP, 4 REPLY, 5 ERROR, 6 SAVE, 7 RESTORE
    flags   uint8     bit 0: an HMAC-SHA256 of all the bytes before it ends the datagram (32 bytes)
    session uint64    chosen at random by the gateway for each INIT; every datagram of the session
                      carries it, replies included
    seq     uint32    sequence number: the gateway starts at a random number and counts up by one per
                      request; a reply carries the number of its request
    time    float64   s: the instant of OUTPUTS, the start of a STEP
    value   float64   the step size of a STEP; the state token of a RESTORE (0 otherwise)
    count   uint16    number of float64 values that follow
    values  float64[count]
    mac     32 bytes  (flag bit 0 only) HMAC-SHA256 under the shared key

INIT carries UTF-8 text instead of values (count is its length in bytes): the device parameters
"name=value;...", then on a second line the device inputs that the values of OUTPUTS and STEP stand
for, and on a third the device outputs wanted in REPLY, each comma-separated (empty: the device's
own order). OUTPUTS carries the inputs at `time` and asks for the outputs then; STEP carries
the inputs held over [time, time + value] and asks the device to advance. REPLY carries the outputs
(after INIT and STEP: those at the new instant; after SAVE: the state token); ERROR carries a UTF-8
message: every refusal is one. SAVE asks the device to keep its state and name it; RESTORE(token)
returns to it.

Trust: the gateway takes replies only from the device's address and port (a connected socket),
of its own session and to its own last request. With a shared key (`load_key`: a file, or an
environment variable, never a command-line argument) every datagram is authenticated both ways,
so that no one on the network can drive the device or feed the run false data.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import struct
from dataclasses import dataclass

MAGIC = b"FXG2"
INIT, OUTPUTS, STEP, REPLY, ERROR, SAVE, RESTORE = 1, 2, 3, 4, 5, 6, 7
AUTHENTICATED = 0x01
_HEAD = struct.Struct("<4sBBQIddH")
_MAC = 32
MIN_KEY_BYTES = 16


class Refused(ValueError):
    """A datagram that is not taken: malformed, or not authenticated as it must be."""


@dataclass(frozen=True)
class Datagram:
    kind: int
    seq: int
    time: float = 0.0
    value: float = 0.0
    values: tuple[float, ...] = ()
    text: str = ""
    session: int = 0

    def encode(self, key: bytes | None = None) -> bytes:
        if self.kind in (INIT, ERROR):
            body = self.text.encode()
            count = len(body)
        else:
            body = struct.pack(f"<{len(self.values)}d", *self.values)
            count = len(self.values)
        data = (
            _HEAD.pack(
                MAGIC, self.kind, AUTHENTICATED if key else 0, self.session, self.seq, self.time, self.value, count
            )
            + body
        )
        return data + hmac.new(key, data, hashlib.sha256).digest() if key else data


def decode(data: bytes, key: bytes | None = None) -> Datagram:
    """The datagram in `data`; with `key`, only one authenticated under it (Refused otherwise)."""
    if len(data) < _HEAD.size:
        raise Refused(f"datagram of {len(data)} bytes is shorter than the {_HEAD.size}-byte header")
    magic, kind, flags, session, seq, time, value, count = _HEAD.unpack_from(data)
    if magic != MAGIC:
        raise Refused(f"datagram magic {magic!r} is not {MAGIC!r}")
    if flags & AUTHENTICATED:
        if key is None:
            raise Refused("the datagram is authenticated, and no key is set here to check it")
        data, mac = data[:-_MAC], data[-_MAC:]
        if len(data) < _HEAD.size or not hmac.compare_digest(mac, hmac.new(key, data, hashlib.sha256).digest()):
            raise Refused("the datagram's authentication does not match the key")
    elif key is not None:
        raise Refused("the datagram is not authenticated, and a key is set here")
    body = data[_HEAD.size :]
    if kind in (INIT, ERROR):
        return Datagram(kind, seq, time, value, text=body[:count].decode("utf-8", "replace"), session=session)
    if len(body) < 8 * count:
        raise Refused(f"datagram announces {count} values but carries {len(body) // 8}")
    return Datagram(kind, seq, time, value, struct.unpack_from(f"<{count}d", body), session=session)


def session_and_seq(data: bytes) -> tuple[int, int] | None:
    """The session and sequence number of a datagram's header, without checking the rest (to
    answer a refused one in its own session); None if it has no FXG2 header."""
    if len(data) < _HEAD.size or data[:4] != MAGIC:
        return None
    _, _, _, session, seq, _, _, _ = _HEAD.unpack_from(data)
    return session, seq


def load_key(path: str | None, variable: str) -> bytes | None:
    """The shared key: the bytes of file `path` (surrounding white space dropped), else those of the
    environment variable `variable`, else None (no authentication)."""
    if path:
        try:
            with open(path, "rb") as f:
                key = f.read().strip()
        except OSError as e:
            raise ValueError(f"key file {path}: {e.strerror}") from None
        where = f"key file {path}"
    elif os.environ.get(variable):
        key, where = os.environ[variable].strip().encode(), f"${variable}"
    else:
        return None
    if len(key) < MIN_KEY_BYTES:
        raise ValueError(
            f"{where} holds {len(key)} bytes: a key needs at least {MIN_KEY_BYTES} (e.g. the output "
            "of `openssl rand -hex 32`)"
        )
    return key
