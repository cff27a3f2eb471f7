"""The payload of DAT PDUs and the configuration of CFG_parameter: values one after the other, each
in its DCP data type, little endian; a string or binary as its length (uint32) and its bytes."""

from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import Any

from .constants import FORMAT, DataType

_LENGTH = struct.Struct("<I")


def encode(types: Sequence[DataType], values: Sequence[Any]) -> bytes:
    out = bytearray()
    for t, v in zip(types, values, strict=True):
        if t in FORMAT:
            out += struct.pack("<" + FORMAT[t], v)
        else:
            raw = v.encode() if isinstance(v, str) else bytes(v)
            out += _LENGTH.pack(len(raw)) + raw
    return bytes(out)


def cast(data_type: DataType, value: Any) -> Any:
    """`value` as `data_type` carries it: a float for float32/float64, an int (rounded, as a discrete
    signal carried in a Real is) for the integer types."""
    if data_type in (DataType.float32, DataType.float64):
        return float(value)
    if data_type in FORMAT:
        return int(round(value))
    return value


def decode(types: Sequence[DataType], data: bytes) -> list[Any]:
    """The values of `types` in `data` (ValueError where it is not exactly that long)."""
    values: list[Any] = []
    at = 0
    for t in types:
        if t in FORMAT:
            size = struct.calcsize(FORMAT[t])
            if at + size > len(data):
                raise ValueError(f"payload of {len(data)} bytes ends inside its {t.name} value {len(values) + 1}")
            values.append(struct.unpack_from("<" + FORMAT[t], data, at)[0])
            at += size
        else:
            if at + 4 > len(data):
                raise ValueError(f"payload of {len(data)} bytes ends inside the length of value {len(values) + 1}")
            (n,) = _LENGTH.unpack_from(data, at)
            if at + 4 + n > len(data):
                raise ValueError(f"payload of {len(data)} bytes ends inside its {t.name} value {len(values) + 1}")
            raw = data[at + 4 : at + 4 + n]
            values.append(raw.decode() if t == DataType.string else bytes(raw))
            at += 4 + n
    if at != len(data):
        raise ValueError(f"payload of {len(data)} bytes, {len(data) - at} more than its {len(types)} values")
    return values


# which source data type may feed a variable of a given type (a lossless widening, or the same)
_WIDER = {
    DataType.uint8: {DataType.uint8},
    DataType.uint16: {DataType.uint8, DataType.uint16},
    DataType.uint32: {DataType.uint8, DataType.uint16, DataType.uint32},
    DataType.uint64: {DataType.uint8, DataType.uint16, DataType.uint32, DataType.uint64},
    DataType.int8: {DataType.int8},
    DataType.int16: {DataType.uint8, DataType.int8, DataType.int16},
    DataType.int32: {DataType.uint8, DataType.uint16, DataType.int8, DataType.int16, DataType.int32},
    DataType.int64: {
        DataType.uint8,
        DataType.uint16,
        DataType.uint32,
        DataType.int8,
        DataType.int16,
        DataType.int32,
        DataType.int64,
    },
    DataType.float32: {DataType.float32},
    DataType.float64: {DataType.float32, DataType.float64},
    DataType.string: {DataType.string},
    DataType.binary: {DataType.binary},
}


def castable(source: DataType, target: DataType) -> bool:
    """Whether a value sent as `source` may be taken into a variable of type `target`."""
    return source in _WIDER.get(target, set())
