"""DCP 1.0 PDUs, encoded and decoded as the specification lays them out: little endian, no
padding, one PDU per UDP datagram (the UDP_IPv4 transport adds nothing around it).

Every PDU starts with its type id (one byte). Then, by family:
- requests of the master (STC_*, CFG_*, INF_*): pdu_seq_id (uint16) and receiver (uint8, the
  slave's id), then the PDU's own fields;
- responses of a slave (RSP_*): resp_seq_id (uint16, the request's pdu_seq_id) and sender (uint8);
- notifications of a slave (NTF_*): sender (uint8);
- data (DAT_*): pdu_seq_id (uint16) and data_id or param_id (uint16), then the payload.

`LAYOUTS` gives each type's fields and their struct formats; a trailing `bytes` field (payload,
configuration, log entries) takes the rest of the PDU. `decode` refuses what does not match,
with the DCP error code a slave answers with: INVALID_LENGTH for a PDU too short or too long
for its type, NOT_SUPPORTED_PDU for an unknown type id.
"""

from __future__ import annotations

import ipaddress
import struct
import uuid as uuidlib
from dataclasses import dataclass
from typing import Any

from .constants import Error, PduType

# the common header of each family, after the type id
_REQUEST = (("pdu_seq_id", "H"), ("receiver", "B"))
_RESPONSE = (("resp_seq_id", "H"), ("sender", "B"))
_NOTIFICATION = (("sender", "B"),)
_DATA = (("pdu_seq_id", "H"), ("data_id", "H"))
_PARAMETER = (("pdu_seq_id", "H"), ("param_id", "H"))
_IPV4 = (("transport_protocol", "B"), ("port", "H"), ("ip_address", "I"))
TAIL = "bytes"  # a field of the rest of the PDU

LAYOUTS: dict[PduType, tuple[tuple[str, str], ...]] = {
    PduType.STC_register: (
        *_REQUEST,
        ("state_id", "B"),
        ("slave_uuid", "16s"),
        ("op_mode", "B"),
        ("major_version", "B"),
        ("minor_version", "B"),
    ),
    PduType.STC_deregister: (*_REQUEST, ("state_id", "B")),
    PduType.STC_prepare: (*_REQUEST, ("state_id", "B")),
    PduType.STC_configure: (*_REQUEST, ("state_id", "B")),
    PduType.STC_initialize: (*_REQUEST, ("state_id", "B")),
    PduType.STC_run: (*_REQUEST, ("state_id", "B"), ("start_time", "q")),
    PduType.STC_do_step: (*_REQUEST, ("state_id", "B"), ("steps", "I")),
    PduType.STC_send_outputs: (*_REQUEST, ("state_id", "B")),
    PduType.STC_stop: (*_REQUEST, ("state_id", "B")),
    PduType.STC_reset: (*_REQUEST, ("state_id", "B")),
    PduType.CFG_time_res: (*_REQUEST, ("numerator", "I"), ("denominator", "I")),
    PduType.CFG_steps: (*_REQUEST, ("steps", "I"), ("data_id", "H")),
    PduType.CFG_input: (*_REQUEST, ("data_id", "H"), ("pos", "H"), ("target_vr", "Q"), ("source_data_type", "B")),
    PduType.CFG_output: (*_REQUEST, ("data_id", "H"), ("pos", "H"), ("source_vr", "Q")),
    PduType.CFG_clear: _REQUEST,
    PduType.CFG_target_network_information: (*_REQUEST, ("data_id", "H"), *_IPV4),
    PduType.CFG_source_network_information: (*_REQUEST, ("data_id", "H"), *_IPV4),
    PduType.CFG_parameter: (*_REQUEST, ("parameter_vr", "Q"), ("source_data_type", "B"), ("configuration", TAIL)),
    PduType.CFG_tunable_parameter: (
        *_REQUEST,
        ("param_id", "H"),
        ("pos", "H"),
        ("parameter_vr", "Q"),
        ("source_data_type", "B"),
    ),
    PduType.CFG_param_network_information: (*_REQUEST, ("param_id", "H"), *_IPV4),
    PduType.CFG_logging: (*_REQUEST, ("log_category", "B"), ("log_level", "B"), ("log_mode", "B")),
    PduType.CFG_scope: (*_REQUEST, ("data_id", "H"), ("scope", "B")),
    PduType.INF_state: _REQUEST,
    PduType.INF_error: _REQUEST,
    PduType.INF_log: (*_REQUEST, ("log_category", "B"), ("log_max_num", "B")),
    PduType.RSP_ack: _RESPONSE,
    PduType.RSP_nack: (*_RESPONSE, ("exp_seq_id", "H"), ("error_code", "H")),
    PduType.RSP_state_ack: (*_RESPONSE, ("state_id", "B")),
    PduType.RSP_error_ack: (*_RESPONSE, ("error_code", "H")),
    PduType.RSP_log_ack: (*_RESPONSE, ("log_entries", TAIL)),
    PduType.NTF_state_changed: (*_NOTIFICATION, ("state_id", "B")),
    PduType.NTF_log: (*_NOTIFICATION, ("time", "q"), ("template_id", "B"), ("payload", TAIL)),
    PduType.DAT_input_output: (*_DATA, ("payload", TAIL)),
    PduType.DAT_parameter: (*_PARAMETER, ("configuration", TAIL)),
}

# the network information fields of the IPv4 transports: CFG_*_network_information for UDP_IPv4
# (and TCP_IPv4) carry port and address; other transports' layouts are not supported here
_STRUCTS = {
    t: (
        struct.Struct("<" + "".join(f for _, f in layout if f != TAIL)),
        tuple(n for n, f in layout if f != TAIL),
        layout[-1][0] if layout[-1][1] == TAIL else None,
    )
    for t, layout in LAYOUTS.items()
}


class PduError(ValueError):
    """A datagram that is not a valid PDU: `error` is the DCP error code to answer with; `type_id`,
    `seq` and `receiver` are what could be read of its header (None where it is too short)."""

    def __init__(self, error: Error, message: str, type_id: int | None = None, seq: int | None = None):
        super().__init__(message)
        self.error, self.type_id, self.seq = error, type_id, seq


@dataclass(frozen=True)
class Pdu:
    """One PDU: its type and its fields by name (LAYOUTS), e.g. Pdu(PduType.CFG_steps,
    {"pdu_seq_id": 3, "receiver": 1, "steps": 1, "data_id": 1})."""

    type_id: PduType
    fields: dict[str, Any]

    def __getitem__(self, name: str) -> Any:
        return self.fields[name]

    def encode(self) -> bytes:
        fixed, names, tail = _STRUCTS[self.type_id]
        missing = [n for n in (*names, *([tail] if tail else [])) if n not in self.fields]
        extra = set(self.fields) - {*names, *([tail] if tail else [])}
        if missing or extra:
            raise ValueError(f"{self.type_id.name}: fields missing {missing}, unknown {sorted(extra)}")
        try:
            body = fixed.pack(*(self.fields[n] for n in names))
        except struct.error as e:
            raise ValueError(f"{self.type_id.name}: {e}") from None
        return bytes([self.type_id]) + body + (bytes(self.fields[tail]) if tail else b"")

    def __str__(self) -> str:
        shown = ", ".join(f"{k}={_shown(k, v)}" for k, v in self.fields.items())
        return f"{self.type_id.name}({shown})"


def make(type_id: PduType, **fields: Any) -> Pdu:
    """A PDU of `type_id` with `fields` (checked against its layout by `encode`)."""
    pdu = Pdu(type_id, fields)
    pdu.encode()
    return pdu


def decode(data: bytes) -> Pdu:
    """The PDU in `data` (PduError: what is wrong with it, and the error code to answer)."""
    if not data:
        raise PduError(Error.INVALID_LENGTH, "an empty datagram: no type id")
    type_id = data[0]
    seq = int.from_bytes(data[1:3], "little") if len(data) >= 3 else None
    try:
        kind = PduType(type_id)
    except ValueError:
        raise PduError(Error.NOT_SUPPORTED_PDU, f"unknown PDU type id 0x{type_id:02X}", type_id, seq) from None
    fixed, names, tail = _STRUCTS[kind]
    size = 1 + fixed.size
    if len(data) < size or (tail is None and len(data) != size):
        want = f"at least {size}" if tail else f"{size}"
        raise PduError(Error.INVALID_LENGTH, f"{kind.name} of {len(data)} bytes: it has {want}", type_id, seq)
    fields = dict(zip(names, fixed.unpack_from(data, 1)))
    if tail:
        fields[tail] = bytes(data[size:])
    return Pdu(kind, fields)


def uuid_bytes(text: str) -> bytes:
    """A slave's uuid as STC_register carries it: its 16 bytes in the order of its text."""
    return uuidlib.UUID(text).bytes


def ip_number(address: str) -> int:
    """An IPv4 address as the network information PDUs carry it (a uint32, little endian on the wire)."""
    return int(ipaddress.IPv4Address(address))


def ip_text(number: int) -> str:
    return str(ipaddress.IPv4Address(number))


def _shown(name: str, value: Any) -> str:
    if name == "slave_uuid":
        return str(uuidlib.UUID(bytes=value))
    if name == "ip_address":
        return ip_text(value)
    if isinstance(value, bytes):
        return value.hex()
    return repr(value)
