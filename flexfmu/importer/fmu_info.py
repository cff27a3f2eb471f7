"""What the master needs to know of an FMU, read once from its modelDescription.xml with fmpy."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fmpy import read_model_description


@dataclass(frozen=True, kw_only=True)
class VariableInfo:
    name: str
    vr: int
    type: str  # Real, Integer, Boolean, String, Enumeration (an FMI 3.0 type as the FMI 2.0 kind it is)
    causality: str
    variability: str
    start: str | None
    unit: str
    description: str
    fmi_type: str = ""  # an FMI 3.0 variable's own type: Float64, Int32, Float32, UInt8, ...


@dataclass(frozen=True, kw_only=True)
class ClockInfo:
    """A time-based periodic input Clock of an FMI 3.0 FMU, which the master ticks in Event Mode:
    at start + shift + k * interval."""

    name: str
    vr: int
    interval: float | None  # intervalVariability constant: its intervalDecimal; fixed: None (fmi3GetIntervalDecimal)
    shift: float


@dataclass(frozen=True, kw_only=True)
class FmuInfo:
    """The interface of one FMU.

    `output_dependencies[name]` lists the inputs an output depends on directly; None means the FMU
    declares nothing, which FMI reads as "depends on every input".
    """

    path: Path
    model_identifier: str
    guid: str
    variables: dict[str, VariableInfo]
    output_dependencies: dict[str, tuple[str, ...] | None]
    default_step: float | None
    can_get_set_state: bool
    ours: bool
    units: dict[str, dict[str, float]] = field(default_factory=dict)  # name -> SI exponents, factor, offset
    variable_step: bool = True  # canHandleVariableCommunicationStepSize
    platforms: tuple[str, ...] = ()  # binaries/<platform>/ folders that hold the model's shared library
    fmi_version: str = "2.0"  # "2.0", or "3.0"
    clocks: tuple[ClockInfo, ...] = ()  # FMI 3.0: its input clocks, ticked in event mode
    interface: str = "CoSimulation"  # the one it runs as: CoSimulation, or ModelExchange where it has no other
    states: int = 0  # Model Exchange: continuous states
    event_indicators: int = 0  # Model Exchange: event indicators (their zero crossings are state events)
    needs_completed_integrator_step: bool = False  # Model Exchange: after every solver step

    @classmethod
    def read(cls, path: Path, interface: str | None = None) -> FmuInfo:
        """The FMU at `path`, as co-simulation where it offers it, else as Model Exchange;
        `interface` ("ModelExchange", "CoSimulation") asks for one."""
        md = read_model_description(str(path), validate=False)
        if md.fmiVersion not in ("2.0", "3.0"):
            raise ValueError(f"FMI version {md.fmiVersion}: only FMI 2.0 and 3.0 are supported")
        if md.coSimulation is None and md.modelExchange is None:
            only = " (it is Scheduled Execution only)" if getattr(md, "scheduledExecution", None) else ""
            raise ValueError(f"the FMU has no CoSimulation or ModelExchange interface{only}: flexfmu runs those")
        me = md.coSimulation is None if interface is None else interface == "ModelExchange"
        kind = md.modelExchange if me else md.coSimulation
        if kind is None:
            raise ValueError(f"the FMU has no {interface} interface")
        token = "instantiationToken" if md.fmiVersion == "3.0" else "guid"
        if not md.guid:
            raise ValueError(f"its modelDescription.xml has no {token}, which instantiating it needs")
        if not kind.modelIdentifier:
            raise ValueError(
                f"its <{'ModelExchange' if me else 'CoSimulation'}> names no modelIdentifier (its binary's name)"
            )
        if me:
            _check_derivatives(md)
        variables = _variables(md)
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
            _check_entries(names)
            clocks = _clocks(md, z) if md.fmiVersion == "3.0" else ()
        step = md.defaultExperiment.stepSize if md.defaultExperiment is not None else None
        return cls(
            path=path,
            model_identifier=kind.modelIdentifier,
            guid=md.guid,
            variables=variables,
            output_dependencies=_dependencies(md, variables),
            default_step=float(step) if step else None,
            can_get_set_state=bool(kind.canGetAndSetFMUstate),
            ours="resources/flexfmu_build.json" in names,
            units=_units(md),
            variable_step=me or bool(md.coSimulation.canHandleVariableCommunicationStepSize),
            platforms=_platforms(names, kind.modelIdentifier),
            fmi_version=md.fmiVersion,
            clocks=clocks,
            interface="ModelExchange" if me else "CoSimulation",
            states=int(md.numberOfContinuousStates or 0) if me else 0,
            event_indicators=int(md.numberOfEventIndicators or 0) if me else 0,
            needs_completed_integrator_step=me and bool(getattr(kind, "needsCompletedIntegratorStep", False)),
        )

    def inputs(self) -> list[str]:
        return [n for n, v in self.variables.items() if v.causality == "input"]

    def outputs(self) -> list[str]:
        return [n for n, v in self.variables.items() if v.causality == "output"]

    def depends(self, output: str) -> tuple[str, ...]:
        """The inputs that `output` depends on directly (all inputs when undeclared)."""
        d = self.output_dependencies[output]
        return tuple(self.inputs()) if d is None else d


# FMI 3.0's types as the FMI 2.0 kinds the master moves (Clock and Binary variables are not connected)
FMI3_KINDS = {
    "Float64": "Real",
    "Float32": "Real",
    **{f"{u}Int{n}": "Integer" for u in ("", "U") for n in (8, 16, 32, 64)},
    "Boolean": "Boolean",
    "String": "String",
    "Enumeration": "Enumeration",
}


def _variables(md: Any) -> dict[str, VariableInfo]:
    variables = {}
    three = md.fmiVersion == "3.0"
    for v in md.modelVariables:
        if three and (v.causality == "independent" or v.type not in FMI3_KINDS or v.dimensions):
            continue  # time, clocks, binaries and arrays: not connected, set or recorded
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None) or ""
        start = None if v.start is None else str(v.start)
        kind = FMI3_KINDS[v.type] if three else v.type
        variables[v.name] = VariableInfo(
            name=v.name,
            vr=v.valueReference,
            type=kind,
            causality=v.causality,
            variability=v.variability,
            start=start,
            unit=unit,
            description=v.description or "",
            fmi_type=v.type if three else "",
        )
    return variables


_TICKED = "flexfmu ticks time-based periodic input clocks of constant or fixed interval, in event mode"


def _clocks(md: Any, archive: zipfile.ZipFile) -> tuple[ClockInfo, ...]:
    """The FMU's clocks, each one the master can tick (a ValueError says why one is not)."""
    declared = [v for v in md.modelVariables if v.type == "Clock"]
    if not declared:
        return ()
    if not md.coSimulation.hasEventMode:
        raise ValueError(f"clock {declared[0].name!r}: the FMU has clocks but no event mode (hasEventMode false)")
    # fmpy 0.3.32 reads no intervalDecimal or shiftDecimal: they come from the XML
    attributes = {e.get("name"): e.attrib for e in ET.fromstring(archive.read("modelDescription.xml")).iter("Clock")}
    clocks = []
    for v in declared:
        a = attributes.get(v.name, {})
        variability = a.get("intervalVariability")
        if v.causality != "input" or variability not in ("constant", "fixed"):
            kind = f"{'an' if v.causality[0] in 'aeiou' else 'a'} {v.causality}"
            raise ValueError(f"clock {v.name!r} is {kind} clock of intervalVariability {variability!r}: {_TICKED} only")
        resolution = float(a.get("resolution", "1"))
        if "intervalDecimal" in a:
            interval: float | None = float(a["intervalDecimal"])
        elif "intervalCounter" in a:
            interval = int(a["intervalCounter"]) / resolution
        else:
            interval = None
        if variability == "constant" and not (interval and math.isfinite(interval) and interval > 0):
            raise ValueError(
                f"clock {v.name!r} is constant but declares no finite interval > 0 (intervalDecimal {interval})"
            )
        shift = float(a["shiftDecimal"]) if "shiftDecimal" in a else int(a.get("shiftCounter", "0")) / resolution
        if not math.isfinite(shift):
            raise ValueError(f"clock {v.name!r}: shift {shift} is no finite time")
        clocks.append(
            ClockInfo(
                name=v.name, vr=v.valueReference, interval=interval if variability == "constant" else None, shift=shift
            )
        )
    return tuple(clocks)


def _check_entries(names: list[str]) -> None:
    """ValueError for an archive entry that would be written outside the FMU's folder."""
    for name in names:
        parts = name.replace("\\", "/").split("/")
        if name.startswith(("/", "\\")) or ".." in parts or (len(name) > 1 and name[1] == ":"):
            raise ValueError(
                f"its archive holds an entry {name!r}, which would be unpacked outside the FMU's folder: "
                "an FMU's files lie inside it; rebuild the FMU, or ask its maker for one without that entry"
            )


def _check_derivatives(md: Any) -> None:
    """ValueError unless the derivatives that ModelStructure lists are those its variables declare
    (the `derivative` attribute): the continuous states a Model Exchange FMU is integrated over."""
    listed = [u.variable for u in md.derivatives]
    where = "ModelStructure's ContinuousStateDerivative" if md.fmiVersion == "3.0" else "ModelStructure's Derivatives"
    for v in listed:
        if getattr(v, "derivative", None) is None:
            raise ValueError(
                f"{where} lists {v.name!r}, which declares no state it is the derivative of (no derivative "
                'attribute): give it derivative="..." or remove it from the list'
            )
    names = {v.name for v in listed}
    for v in md.modelVariables:
        if getattr(v, "derivative", None) is not None and v.name not in names:
            raise ValueError(
                f"{v.name!r} is declared the derivative of {v.derivative.name!r}, and {where} does not list it: "
                "a Model Exchange FMU's states are the derivatives listed there"
            )


def _dependencies(md: Any, variables: dict[str, VariableInfo]) -> dict[str, tuple[str, ...] | None]:
    """The inputs each output depends on directly, as ModelStructure/Outputs declares (None: undeclared)."""
    inputs = tuple(n for n, v in variables.items() if v.causality == "input")
    deps: dict[str, tuple[str, ...] | None] = {n: None for n, v in variables.items() if v.causality == "output"}
    for u in md.outputs:
        if u.dependencies is not None:
            deps[u.variable.name] = tuple(d.name for d in u.dependencies if d.name in inputs)
    return deps


def _platforms(names: list[str], identifier: str) -> tuple[str, ...]:
    """The binaries/<platform>/ folders of the archive `names` that hold the model's shared library."""
    found = {
        n.split("/")[1]
        for n in names
        if n.startswith("binaries/") and n.count("/") == 2 and n.split("/")[2].rsplit(".", 1)[0] == identifier
    }
    return tuple(sorted(found))


def _units(md: Any) -> dict[str, dict[str, float]]:
    """Each UnitDefinition's SI exponents, factor and offset (only those that differ from the default)."""
    units = {}
    for u in md.unitDefinitions:
        b = u.baseUnit
        keys = ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset")
        units[u.name] = (
            {} if b is None else {k: getattr(b, k) for k in keys if getattr(b, k) != (1.0 if k == "factor" else 0)}
        )
    return units
