"""The DCP slave description (`.dcpx`, the XML a DCP 1.0 slave is described by), read and written.

What flexfmu uses of it: the slave's name and uuid, its operating modes (soft real time, non-real
time with its steps), its time resolutions, its heartbeat, its UDP_IPv4 control address and data
ports, its capability flags, and its variables (name, value reference, causality, data type,
start value, unit). A description that breaks a rule is refused with `DescriptionError`, which names
the file, the element and what to give instead; nothing of it is run or followed outside it.
"""

from __future__ import annotations

import uuid as uuidlib
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

from lxml import etree

from .constants import DataType, OpMode

# the element of each data type in a variable's causality element
TYPE_ELEMENT = {
    DataType.int8: "Int8",
    DataType.int16: "Int16",
    DataType.int32: "Int32",
    DataType.int64: "Int64",
    DataType.uint8: "Uint8",
    DataType.uint16: "Uint16",
    DataType.uint32: "Uint32",
    DataType.uint64: "Uint64",
    DataType.float32: "Float32",
    DataType.float64: "Float64",
    DataType.string: "String",
    DataType.binary: "Binary",
}
_ELEMENT_TYPE = {v: k for k, v in TYPE_ELEMENT.items()}
CAUSALITY_ELEMENT = {
    "input": "Input",
    "output": "Output",
    "parameter": "Parameter",
    "structuralParameter": "StructuralParameter",
}
_ELEMENT_CAUSALITY = {v: k for k, v in CAUSALITY_ELEMENT.items()}
CAPABILITIES = (
    "canAcceptConfigPdus",
    "canHandleReset",
    "canHandleVariableSteps",
    "canMonitorHeartbeat",
    "canProvideLogOnRequest",
    "canProvideLogOnNotification",
)
_MAX_BYTES = 4 * 1024 * 1024  # a description larger than this is not read


class DescriptionError(ValueError):
    """A slave description that cannot be used: `where` (file and element) and the fix in the message."""


@dataclass(frozen=True)
class DcpVariable:
    name: str
    value_reference: int
    causality: str  # input, output, parameter or structuralParameter
    data_type: DataType
    start: Any = None
    unit: str = ""
    description: str = ""
    # a vector (Dimensions): its length, constant or the value of a structural parameter
    dimension: int | None = None
    linked_vr: int | None = None
    variability: str = ""  # fixed, tunable, discrete or continuous ("": by causality and type)

    @property
    def variability_written(self) -> str:
        """As a description states it: a parameter fixed (flexfmu sets parameters before the run
        only), an input or output continuous if a float, else discrete."""
        if self.variability:
            return self.variability
        if self.causality.endswith("arameter"):
            return "fixed"
        return "continuous" if self.data_type in (DataType.float32, DataType.float64) else "discrete"


@dataclass(frozen=True)
class LogTemplate:
    """A log entry's shape: its category, level (0 fatal .. 4 debug) and message, whose %float64,
    %string, ... placeholders the entry's values fill in order."""

    category: int
    level: int
    message: str


@dataclass(frozen=True)
class SlaveDescription:
    name: str
    uuid: str
    variables: tuple[DcpVariable, ...]
    op_modes: frozenset[OpMode] = frozenset({OpMode.NRT, OpMode.SRT})
    resolution: Fraction = Fraction(1, 1000)  # s per step (TimeRes Resolution numerator/denominator)
    resolution_fixed: bool = True
    host: str = "127.0.0.1"  # UDP_IPv4 Control
    port: int = 8080
    data_ports: tuple[int, int] = (1024, 65535)  # AvailablePortRange of DAT_input_output
    heartbeat: Fraction | None = None  # MaximumPeriodicInterval, s
    capabilities: dict[str, bool] = field(default_factory=dict)
    nrt_steps: tuple[int, int] = (1, 1)  # NonRealTime minSteps, maxSteps
    log_categories: dict[int, str] = field(default_factory=dict)  # <Log><Categories>: id -> name
    log_templates: dict[int, LogTemplate] = field(default_factory=dict)  # <Log><Templates>: id -> template

    def variable(self, vr: int) -> DcpVariable | None:
        for v in self.variables:
            if v.value_reference == vr:
                return v
        return None

    def named(self, name: str) -> DcpVariable | None:
        for v in self.variables:
            if v.name == name:
                return v
        return None

    def can(self, flag: str) -> bool:
        return bool(self.capabilities.get(flag, False))


def write(desc: SlaveDescription, path: Path) -> Path:
    """Write `desc` as a .dcpx file at `path` (its folder must exist)."""
    root = etree.Element(
        "dcpSlaveDescription",
        dcpMajorVersion="1",
        dcpMinorVersion="0",
        dcpSlaveName=desc.name,
        uuid=desc.uuid,
        generationTool="flexfmu",
        variableNamingConvention="flat",
    )
    _write_modes(root, desc)
    _write_transport(root, desc)
    variables = etree.SubElement(root, "Variables")
    for v in desc.variables:
        attrs = {"name": v.name, "valueReference": str(v.value_reference)}
        if v.description:
            attrs["description"] = v.description
        attrs["variability"] = v.variability_written
        element = etree.SubElement(variables, "Variable", attrs)
        causality = etree.SubElement(element, CAUSALITY_ELEMENT[v.causality])
        typed = etree.SubElement(causality, TYPE_ELEMENT[v.data_type])
        if v.start is not None:
            typed.set("start", _text(v.start))
        if v.unit and v.data_type in (DataType.float32, DataType.float64):
            typed.set("unit", v.unit)
    if desc.log_categories:
        log = etree.SubElement(root, "Log")
        categories = etree.SubElement(log, "Categories")
        for cid, name in sorted(desc.log_categories.items()):
            etree.SubElement(categories, "Category", id=str(cid), name=name)
        templates = etree.SubElement(log, "Templates")
        for tid, t in sorted(desc.log_templates.items()):
            etree.SubElement(
                templates, "Template", id=str(tid), category=str(t.category), level=str(t.level), msg=t.message
            )
    path.write_bytes(etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True))
    return path


def _write_modes(root: Any, desc: SlaveDescription) -> None:
    """OpMode, TimeRes and Heartbeat."""
    op = etree.SubElement(root, "OpMode")
    if OpMode.HRT in desc.op_modes:
        etree.SubElement(op, "HardRealTime")
    if OpMode.SRT in desc.op_modes:
        etree.SubElement(op, "SoftRealTime")
    if OpMode.NRT in desc.op_modes:
        low, high = desc.nrt_steps
        etree.SubElement(
            op,
            "NonRealTime",
            defaultSteps=str(low),
            fixedSteps="true" if low == high else "false",
            minSteps=str(low),
            maxSteps=str(high),
        )
    time_res = etree.SubElement(root, "TimeRes")
    etree.SubElement(
        time_res,
        "Resolution",
        numerator=str(desc.resolution.numerator),
        denominator=str(desc.resolution.denominator),
        fixed="true" if desc.resolution_fixed else "false",
        recommended="true",
    )
    if desc.heartbeat is not None:
        beat = etree.SubElement(root, "Heartbeat")
        etree.SubElement(
            beat,
            "MaximumPeriodicInterval",
            numerator=str(desc.heartbeat.numerator),
            denominator=str(desc.heartbeat.denominator),
        )


def _write_transport(root: Any, desc: SlaveDescription) -> None:
    """TransportProtocols (UDP_IPv4) and CapabilityFlags."""
    udp = etree.SubElement(etree.SubElement(root, "TransportProtocols"), "UDP_IPv4")
    etree.SubElement(udp, "Control", host=desc.host, port=str(desc.port))
    for kind in ("DAT_input_output", "DAT_parameter"):
        dat = etree.SubElement(udp, kind, host=desc.host)
        etree.SubElement(dat, "AvailablePortRange", {"from": str(desc.data_ports[0]), "to": str(desc.data_ports[1])})
    etree.SubElement(root, "CapabilityFlags", {k: "true" if desc.can(k) else "false" for k in CAPABILITIES})


def read(path: Path) -> SlaveDescription:
    """The slave description in `path` (DescriptionError: what is wrong, where, and what to give)."""
    path = Path(path)
    where = str(path)
    try:
        size = path.stat().st_size
    except OSError as e:
        raise DescriptionError(f"{where}: cannot read the slave description: {e.strerror}") from None
    if size > _MAX_BYTES:
        raise DescriptionError(f"{where}: {size} bytes, more than a slave description may be ({_MAX_BYTES})")
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False)
    try:
        root = etree.fromstring(path.read_bytes(), parser)
    except etree.XMLSyntaxError as e:
        raise DescriptionError(f"{where}: not well-formed XML: {e}") from None
    if root.tag != "dcpSlaveDescription":
        raise DescriptionError(
            f"{where}: the root element is <{root.tag}>: a DCP slave description is <dcpSlaveDescription>"
        )
    if (root.get("dcpMajorVersion"), root.get("dcpMinorVersion")) != ("1", "0"):
        raise DescriptionError(
            f"{where}: <dcpSlaveDescription> dcpMajorVersion={root.get('dcpMajorVersion')!r} "
            f"dcpMinorVersion={root.get('dcpMinorVersion')!r}: flexfmu speaks DCP 1.0 (give 1 and 0)"
        )
    name = _required(root, "dcpSlaveName", where)
    uuid = _required(root, "uuid", where)
    try:
        uuid = str(uuidlib.UUID(uuid))
    except ValueError:
        raise DescriptionError(f"{where}: <dcpSlaveDescription> uuid={uuid!r} is not a UUID") from None
    modes, nrt_steps = _op_modes(root, where)
    resolution, fixed = _resolution(root, where)
    host, port, data_ports = _udp(root, where)
    heartbeat = None
    interval = root.find("Heartbeat/MaximumPeriodicInterval")
    if interval is not None:
        heartbeat = Fraction(
            _int(interval, "numerator", where, default=1, low=1), _int(interval, "denominator", where, default=1, low=1)
        )
    flags = root.find("CapabilityFlags")
    if flags is None:
        raise DescriptionError(f"{where}: no <CapabilityFlags>: give one (every flag defaults to false)")
    capabilities = {k: _bool(flags, k, where) for k in CAPABILITIES}
    return SlaveDescription(
        name=name,
        uuid=uuid,
        variables=_variables(root, where),
        op_modes=modes,
        resolution=resolution,
        resolution_fixed=fixed,
        host=host,
        port=port,
        data_ports=data_ports,
        heartbeat=heartbeat,
        capabilities=capabilities,
        nrt_steps=nrt_steps,
        **_log(root, where),
    )


def _log(root: Any, where: str) -> dict[str, Any]:
    categories = {
        _int(c, "id", where, low=0, high=255): _required(c, "name", where)
        for c in root.findall("Log/Categories/Category")
    }
    templates = {
        _int(t, "id", where, low=0, high=255): LogTemplate(
            _int(t, "category", where, low=0, high=255),
            _int(t, "level", where, low=0, high=4),
            _required(t, "msg", where),
        )
        for t in root.findall("Log/Templates/Template")
    }
    return {"log_categories": categories, "log_templates": templates}


def _op_modes(root: Any, where: str) -> tuple[frozenset[OpMode], tuple[int, int]]:
    op = root.find("OpMode")
    if op is None or len(op) == 0:
        raise DescriptionError(f"{where}: no <OpMode> with a mode: give <SoftRealTime/> or <NonRealTime/> in it")
    modes = {"HardRealTime": OpMode.HRT, "SoftRealTime": OpMode.SRT, "NonRealTime": OpMode.NRT}
    found = set()
    nrt_steps = (1, 1)
    for child in op:
        if child.tag not in modes:
            raise DescriptionError(
                f"{where}: <OpMode> holds <{child.tag}>: give HardRealTime, SoftRealTime or NonRealTime"
            )
        found.add(modes[child.tag])
        if child.tag == "NonRealTime":
            default = _int(child, "defaultSteps", where, default=1, low=1)
            if _bool(child, "fixedSteps", where, default=True):
                nrt_steps = (default, default)
            else:
                nrt_steps = (
                    _int(child, "minSteps", where, default=1, low=1),
                    _int(child, "maxSteps", where, default=2**32 - 1, low=1),
                )
    return frozenset(found), nrt_steps


def _resolution(root: Any, where: str) -> tuple[Fraction, bool]:
    res = root.find("TimeRes/Resolution")
    if res is None:
        raise DescriptionError(
            f'{where}: no <TimeRes><Resolution>: give the slave\'s time resolution, e.g. numerator="1" denominator="1000"'
        )
    numerator = _int(res, "numerator", where, default=1, low=1)
    denominator = _int(res, "denominator", where, default=1000, low=1)
    return Fraction(numerator, denominator), _bool(res, "fixed", where, default=True)


def _udp(root: Any, where: str) -> tuple[str, int, tuple[int, int]]:
    udp = root.find("TransportProtocols/UDP_IPv4")
    if udp is None:
        raise DescriptionError(
            f"{where}: no <TransportProtocols><UDP_IPv4>: flexfmu speaks DCP over UDP_IPv4 only (TCP and CAN are not supported)"
        )
    control = udp.find("Control")
    if control is None or control.get("host") is None or control.get("port") is None:
        raise DescriptionError(
            f"{where}: <UDP_IPv4> has no <Control host=... port=...>: give the slave's control address"
        )
    port = _int(control, "port", where, low=1, high=65535)
    ports = (1024, 65535)
    span = udp.find("DAT_input_output/AvailablePortRange")
    if span is not None:
        ports = (_int(span, "from", where, low=1, high=65535), _int(span, "to", where, low=1, high=65535))
    return control.get("host"), port, ports


def _variables(root: Any, where: str) -> tuple[DcpVariable, ...]:
    block = root.find("Variables")
    if block is None:
        raise DescriptionError(f"{where}: no <Variables>: give the slave's variables")
    out: list[DcpVariable] = []
    seen_vr: dict[int, str] = {}
    seen_name: set[str] = set()
    for element in block.findall("Variable"):
        name = _required(element, "name", where, "Variable")
        here = f"{where}: <Variable name={name!r}>"
        vr = _int(element, "valueReference", here, low=0, high=2**64 - 1)
        if vr in seen_vr:
            raise DescriptionError(f"{here}: valueReference {vr} is {seen_vr[vr]!r}'s too: give each variable its own")
        if name in seen_name:
            raise DescriptionError(f"{here}: a second variable of that name: give each variable its own")
        seen_vr[vr] = name
        seen_name.add(name)
        kinds = [c for c in element if c.tag in _ELEMENT_CAUSALITY]
        if len(kinds) != 1:
            raise DescriptionError(f"{here}: give exactly one of <Input>, <Output>, <Parameter>, <StructuralParameter>")
        typed = [c for c in kinds[0] if c.tag in _ELEMENT_TYPE]
        if len(typed) != 1:
            raise DescriptionError(f"{here}: <{kinds[0].tag}> needs one type element (Float64, Int32, Uint8, ...)")
        data_type = _ELEMENT_TYPE[typed[0].tag]
        start = typed[0].get("start")
        out.append(
            DcpVariable(
                name=name,
                value_reference=vr,
                causality=_ELEMENT_CAUSALITY[kinds[0].tag],
                data_type=data_type,
                start=_value(data_type, start, here) if start is not None else None,
                unit=typed[0].get("unit", ""),
                description=element.get("description", ""),
                variability=element.get("variability", ""),
                **_dimension(kinds[0], here),
            )
        )
    if not out:
        raise DescriptionError(f"{where}: <Variables> is empty: give the slave's variables")
    for v in out:
        if v.linked_vr is not None and not any(
            p.value_reference == v.linked_vr and p.causality == "structuralParameter" for p in out
        ):
            raise DescriptionError(
                f'{where}: <Variable name={v.name!r}>: its <Dimension linkedVR="{v.linked_vr}"> names no structural parameter'
            )
    return tuple(out)


def _dimension(causality: Any, where: str) -> dict[str, int]:
    dims = causality.findall("Dimensions/Dimension")
    if not dims:
        return {}
    if len(dims) > 1:
        raise DescriptionError(f"{where}: {len(dims)} <Dimension>s: flexfmu takes vectors (one dimension) only")
    if dims[0].get("linkedVR") is not None:
        return {"linked_vr": _int(dims[0], "linkedVR", where, low=0, high=2**64 - 1)}
    return {"dimension": _int(dims[0], "constant", where, low=1)}


def parse_value(data_type: DataType, text: str) -> Any:
    """A value of `data_type` written as text (ValueError where it is not one)."""
    if data_type in (DataType.float32, DataType.float64):
        return float(text.split()[0]) if text.split() else float(text)
    if data_type == DataType.string:
        return text
    if data_type == DataType.binary:
        return bytes.fromhex(text)
    if text.strip().lower() in ("true", "false"):
        return int(text.strip().lower() == "true")
    return int(text.split()[0]) if text.split() else int(text)


def _value(data_type: DataType, text: str, where: str) -> Any:
    try:
        return parse_value(data_type, text)
    except (ValueError, IndexError):
        raise DescriptionError(f"{where}: start={text!r} is not a {data_type.name}") from None


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, bytes):
        return value.hex()
    return str(value)


def _required(element: Any, name: str, where: str, tag: str | None = None) -> str:
    value = element.get(name)
    if value is None or not value.strip():
        raise DescriptionError(f"{where}: <{tag or element.tag}> has no {name}: give one")
    return str(value)


def _int(element: Any, name: str, where: str, default: int | None = None, low: int = 0, high: int = 2**32 - 1) -> int:
    text = element.get(name)
    if text is None:
        if default is None:
            raise DescriptionError(f"{where}: <{element.tag}> has no {name}: give one")
        return default
    try:
        value = int(text)
    except ValueError:
        raise DescriptionError(f"{where}: <{element.tag}> {name}={text!r} is not a whole number") from None
    if not low <= value <= high:
        raise DescriptionError(f"{where}: <{element.tag}> {name}={value}: give one from {low} to {high}")
    return value


def _bool(element: Any, name: str, where: str, default: bool = False) -> bool:
    text = element.get(name)
    if text is None:
        return default
    if text not in ("true", "false", "1", "0"):
        raise DescriptionError(f"{where}: <{element.tag}> {name}={text!r}: give true or false")
    return text in ("true", "1")
