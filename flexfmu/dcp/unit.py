"""What a DCP slave serves: one of flexfmu's models, or a co-simulation FMU (FMI 2.0 or 3.0) given
by path, behind one small interface (`Unit`). Its variables are given DCP value references and
data types: a model's are its declaration order; an FMU's are its own value references.

Data types: Real/Float64 as float64, Float32 as float32, Integer/Int32 as int32 (and FMI 3.0's
other integer types as themselves), Boolean as uint8. String parameters are strings.
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterable
from typing import Any, Protocol

from .. import models
from ..model import Model
from .constants import DataType
from .description import DcpVariable

_MODEL_TYPES = {
    "Real": DataType.float64,
    "Integer": DataType.int32,
    "Boolean": DataType.uint8,
    "String": DataType.string,
}
_FMI_TYPES = {
    "Real": DataType.float64,
    "Float64": DataType.float64,
    "Float32": DataType.float32,
    "Integer": DataType.int32,
    "Int8": DataType.int8,
    "Int16": DataType.int16,
    "Int32": DataType.int32,
    "Int64": DataType.int64,
    "UInt8": DataType.uint8,
    "UInt16": DataType.uint16,
    "UInt32": DataType.uint32,
    "UInt64": DataType.uint64,
    "Boolean": DataType.uint8,
    "String": DataType.string,
}


class Unit(Protocol):
    """A steppable thing with value-referenced inputs, outputs and parameters."""

    name: str
    variables: tuple[DcpVariable, ...]
    step_size: float | None  # the step it is made for (None: any)

    def set(self, values: dict[int, Any]) -> None: ...

    def get(self, vrs: Iterable[int]) -> list[Any]: ...

    def initialize(self, time: float) -> None: ...

    def update_outputs(self, time: float) -> None: ...

    def step(self, time: float, step_size: float) -> None: ...

    def close(self) -> None: ...


def model_class(name: str) -> type[Model]:
    for cls_name in models.__all__:
        if cls_name.lower() == name.lower().replace("_", ""):
            cls: type[Model] = getattr(models, cls_name)
            return cls
    raise ValueError(f"no model {name!r}; give one of: {', '.join(models.__all__)}")


class ModelUnit:
    """One of flexfmu's plain-Python models (value reference: its variable's index)."""

    def __init__(self, cls: type[Model]):
        self.cls, self.name = cls, cls.__name__
        self.model = cls()
        self.step_size = cls.fixed_step
        self._names = [v.name for v in cls.variables]
        self._casts = [type(v.start) for v in cls.variables]
        self.variables = tuple(
            DcpVariable(v.name, i, v.causality, _MODEL_TYPES[v.type_name], v.start, v.unit or "", v.description or "")
            for i, v in enumerate(cls.variables)
            if v.causality in ("input", "output", "parameter")
        )

    def set(self, values: dict[int, Any]) -> None:
        for vr, value in values.items():
            cast = self._casts[vr]
            setattr(self.model, self._names[vr], bool(value) if cast is bool else cast(value))

    def get(self, vrs: Iterable[int]) -> list[Any]:
        return [getattr(self.model, self._names[vr]) for vr in vrs]

    def initialize(self, time: float) -> None:
        self.model.initialize(time)

    def update_outputs(self, time: float) -> None:
        self.model.update_outputs(time)

    def step(self, time: float, step_size: float) -> None:
        self.model.step(time, step_size)

    def close(self) -> None:
        pass


class FmuUnit:
    """A co-simulation FMU through fmpy (FMI 2.0 or 3.0), instantiated without event mode."""

    def __init__(self, path: str):
        from fmpy import extract, read_model_description
        from fmpy.simulation import instantiate_fmu

        self.md = read_model_description(path)
        if self.md.coSimulation is None:
            raise ValueError(f"{path}: not a co-simulation FMU (it has no <CoSimulation>)")
        self.name = self.md.modelName
        self._folder = tempfile.mkdtemp(prefix="flexfmu_dcp_")
        self.fmu = instantiate_fmu(extract(path, self._folder), self.md, fmi_type="CoSimulation")
        self._v3 = self.md.fmiVersion.startswith("3")
        experiment = self.md.defaultExperiment
        self.step_size = float(experiment.stepSize) if experiment and experiment.stepSize else None
        self._types = {}
        chosen = []
        for v in self.md.modelVariables:
            if v.causality not in ("input", "output", "parameter") or v.type not in _FMI_TYPES:
                continue
            if v.causality == "parameter" and v.variability not in ("fixed", "tunable"):
                continue
            self._types[v.valueReference] = v.type
            start = _start(v)
            chosen.append(
                DcpVariable(
                    v.name, v.valueReference, v.causality, _FMI_TYPES[v.type], start, v.unit or "", v.description or ""
                )
            )
        self.variables = tuple(chosen)
        self._initialized = False

    def _call(self, what: str, vrs: list[int], values: list[Any] | None = None) -> Any:
        by_type: dict[str, tuple[list[int], list[Any]]] = {}
        for i, vr in enumerate(vrs):
            kind = self._types[vr]
            if not self._v3:
                kind = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String"}[kind]
            slot = by_type.setdefault(kind, ([], []))
            slot[0].append(vr)
            slot[1].append(values[i] if values is not None else None)
        got: dict[int, Any] = {}
        for kind, (refs, vals) in by_type.items():
            fn = getattr(self.fmu, f"{what}{kind}")
            if values is None:
                got.update(zip(refs, fn(refs)))
            else:
                fn(refs, vals)
        return [got[vr] for vr in vrs] if values is None else None

    def set(self, values: dict[int, Any]) -> None:
        if values:
            self._call("set", list(values), list(values.values()))

    def get(self, vrs: Iterable[int]) -> list[Any]:
        vrs = list(vrs)
        return self._call("get", vrs) if vrs else []

    def initialize(self, time: float) -> None:
        if self._initialized:
            raise RuntimeError("the FMU is initialized once per instantiation: give STC_reset only after a run ends")
        if self._v3:
            self.fmu.enterInitializationMode(startTime=time)
        else:
            self.fmu.setupExperiment(startTime=time)
            self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self._initialized = True

    def update_outputs(self, time: float) -> None:
        pass  # an FMU computes its outputs from the inputs set when they are read

    def step(self, time: float, step_size: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=time, communicationStepSize=step_size)

    def close(self) -> None:
        try:
            if self._initialized:
                self.fmu.terminate()
            self.fmu.freeInstance()
        finally:
            shutil.rmtree(self._folder, ignore_errors=True)


def _start(v: Any) -> Any:
    if v.start is None:
        return None
    if v.type in ("Real", "Float64", "Float32"):
        return float(v.start)
    if v.type == "Boolean":
        return 1 if str(v.start).lower() in ("true", "1") else 0
    if v.type == "String":
        return str(v.start)
    return int(v.start)


def open_unit(what: str) -> Unit:
    """A model by name (e.g. sensor), or an FMU by path (ending .fmu)."""
    if what.endswith(".fmu"):
        return FmuUnit(what)
    return ModelUnit(model_class(what))
