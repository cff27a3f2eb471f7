"""What the master needs to know of an FMU, read once from its modelDescription.xml with fmpy."""
from __future__ import annotations

import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from fmpy import read_model_description


@dataclass(frozen=True)
class VariableInfo:
    name: str
    vr: int
    type: str  # Real, Integer, Boolean, String, Enumeration
    causality: str
    variability: str
    start: str | None
    unit: str
    description: str


@dataclass(frozen=True)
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

    @classmethod
    def read(cls, path: Path) -> FmuInfo:
        md = read_model_description(str(path), validate=False)
        if md.fmiVersion != "2.0":
            raise ValueError(f"FMI version {md.fmiVersion}: only FMI 2.0 is supported")
        if md.coSimulation is None:
            raise ValueError("the FMU has no CoSimulation interface")
        variables = {}
        for v in md.modelVariables:
            unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None) or ""
            variables[v.name] = VariableInfo(v.name, v.valueReference, v.type, v.causality, v.variability,
                                             None if v.start is None else str(v.start), unit,
                                             v.description or "")
        inputs = tuple(n for n, v in variables.items() if v.causality == "input")
        deps: dict[str, tuple[str, ...] | None] = {n: None for n, v in variables.items() if v.causality == "output"}
        for u in md.outputs:
            if u.dependencies is not None:
                deps[u.variable.name] = tuple(d.name for d in u.dependencies if d.name in inputs)
        identifier = md.coSimulation.modelIdentifier
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
            ours = "resources/flexfmu_build.json" in names
        platforms = tuple(sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") == 2
                                  and n.split("/")[2].rsplit(".", 1)[0] == identifier}))
        step = md.defaultExperiment.stepSize if md.defaultExperiment is not None else None
        units = {}
        for u in md.unitDefinitions:
            b = u.baseUnit
            units[u.name] = {} if b is None else {
                k: getattr(b, k) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset")
                if getattr(b, k) != (1.0 if k == "factor" else 0)}
        return cls(path, md.coSimulation.modelIdentifier, md.guid, variables, deps,
                   float(step) if step else None, bool(md.coSimulation.canGetAndSetFMUstate), ours, units,
                   bool(md.coSimulation.canHandleVariableCommunicationStepSize), platforms)

    def inputs(self) -> list[str]:
        return [n for n, v in self.variables.items() if v.causality == "input"]

    def outputs(self) -> list[str]:
        return [n for n, v in self.variables.items() if v.causality == "output"]

    def depends(self, output: str) -> tuple[str, ...]:
        """The inputs that `output` depends on directly (all inputs when undeclared)."""
        d = self.output_dependencies[output]
        return tuple(self.inputs()) if d is None else d
