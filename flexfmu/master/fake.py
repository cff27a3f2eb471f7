"""An in-memory component for the master's tests: a `Simulator` (simulator.py) as the FMU-backed
components are, with a Python function for its step and no FMU behind it, as httpx's mock
transport stands beside its real one.

    gain = FakeModel(inputs={"u": 0.0}, outputs={"y": 0.0}, parameters={"k": 2.0},
                     step=lambda v, t, h: v.update(y=v["k"] * v["u"]), feedthrough={"y": ("u",)})
    desc = SystemDescription(..., components={"gain": gain.spec("gain", step=Fraction(1, 100))}, ...)
    execute(desc, component_factory=fakes({"gain": gain}))
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

from ..importer.fmu_info import FmuInfo, VariableInfo
from ..importer.system import ComponentSpec, Value
from .errors import ComponentFailure
from .simulator import Reader, Simulator, Stepper, Writer

Values = dict[str, Any]  # a fake's variables by name: inputs, outputs and parameters


@dataclass
class FakeModel:
    """What a fake component is: its variables with their start values, and `step(values, t, h)`,
    which updates the outputs in `values` from the inputs and parameters there. `feedthrough`
    names the inputs each output depends on directly (none: the output is computed in the step
    only, like a sampled component's). `output(values)` recomputes the direct-feedthrough outputs
    when an input is set, if given. `fail_at`: a step at or after this time fails with Error."""

    inputs: Mapping[str, float] = field(default_factory=dict)
    outputs: Mapping[str, float] = field(default_factory=dict)
    parameters: Mapping[str, float] = field(default_factory=dict)
    step: Callable[[Values, float, float], None] = lambda values, t, h: None
    feedthrough: Mapping[str, Sequence[str]] = field(default_factory=dict)
    output: Callable[[Values], None] | None = None
    fail_at: float | None = None
    units: Mapping[str, str] = field(default_factory=dict)  # variable -> unit (none: no unit)

    def info(self, name: str) -> FmuInfo:
        """The interface an FMU of this model would declare (all Real)."""
        variables: dict[str, VariableInfo] = {}
        for causality, entries in (("input", self.inputs), ("output", self.outputs), ("parameter", self.parameters)):
            for var, start in entries.items():
                variables[var] = VariableInfo(
                    name=var,
                    vr=len(variables),
                    type="Real",
                    causality=causality,
                    variability="tunable" if causality == "parameter" else "continuous",
                    start=str(start),
                    unit=self.units.get(var, ""),
                    description=f"fake {causality}",
                )
        deps: dict[str, tuple[str, ...] | None] = {out: tuple(self.feedthrough.get(out, ())) for out in self.outputs}
        return FmuInfo(
            path=Path(f"<fake {name}>"),
            model_identifier="Fake",
            guid=f"fake-{name}",
            variables=variables,
            output_dependencies=deps,
            default_step=None,
            can_get_set_state=False,
            ours=False,
        )

    def spec(self, name: str, step: Fraction, parameters: Mapping[str, Value] | None = None) -> ComponentSpec:
        """The component `name` of a system, stepping every `step` s."""
        return ComponentSpec(
            name=name,
            source=Path(f"<fake {name}>"),
            info=self.info(name),
            step=step,
            parameters=dict(parameters or {}),
            where=f"fake component {name!r}",
        )


class FakeComponent:
    """A live instance of a `FakeModel`: its variables in a dict, every call recorded in `calls`."""

    def __init__(self, spec: ComponentSpec, model: FakeModel):
        self.spec, self.name, self.info, self.model = spec, spec.name, spec.info, model
        self.values: Values = {**model.inputs, **model.outputs, **model.parameters}
        self.by_vr = {v.vr: n for n, v in spec.info.variables.items()}
        self.time = 0.0
        self.calls: list[str] = []
        self.released = False

    def instantiate(self, start_time: float, stop_time: float) -> None:
        self.calls.append("instantiate")
        self.time = start_time

    def exit_initialization(self) -> None:
        self.calls.append("exit_initialization")

    def reader(self, type_name: str, vrs: Sequence[int]) -> Reader:
        names = [self.by_vr[vr] for vr in vrs]
        return lambda: [self.values[n] for n in names]

    def writer(self, type_name: str, vrs: Sequence[int]) -> Writer:
        names = [self.by_vr[vr] for vr in vrs]

        def write(values: Sequence[Value]) -> None:
            self.values.update(zip(names, values))
            if self.model.output is not None:
                self.model.output(self.values)

        return write

    def stepper(self) -> Stepper:
        def do_step(t: float, h: float) -> None:
            self.calls.append(f"step {t:.9g} {h:.9g}")
            if self.model.fail_at is not None and t >= self.model.fail_at - 1e-12:
                raise ComponentFailure(self.name, "fmi2DoStep", t, "Error", "the fake fails here, as told")
            self.model.step(self.values, t, h)

        return do_step

    def failure(self, error: Exception, call: str = "FMI call") -> ComponentFailure:
        if isinstance(error, ComponentFailure):
            return error
        return ComponentFailure(self.name, call, self.time, "Error", str(error))

    def read_call(self, type_name: str) -> str:
        return f"get {type_name}"

    def set_values(self, values: Mapping[str, Value]) -> None:
        self.calls.append("set " + " ".join(sorted(values)))
        self.values.update(values)

    def save_state(self) -> bytes:
        """Its variables, as JSON (data only: restoring runs no code)."""
        return json.dumps(self.values).encode()

    def restore_state(self, data: bytes, position: Mapping[str, Any]) -> None:
        self.calls.append("restore")
        self.values.update(json.loads(data))

    def clock_position(self) -> dict[str, Any]:
        return {}

    def release(self) -> None:
        self.calls.append("release")
        self.released = True


def fakes(models: Mapping[str, FakeModel]) -> Callable[[ComponentSpec, bool], FakeComponent]:
    """A component factory for `execute`: each component by name from `models`, kept in
    `factory.made` for the test to look at after the run."""
    made: dict[str, FakeComponent] = {}

    def factory(spec: ComponentSpec, logging_on: bool = False) -> FakeComponent:
        made[spec.name] = FakeComponent(spec, models[spec.name])
        return made[spec.name]

    factory.made = made  # type: ignore[attr-defined]
    return factory


def _is_a_simulator(c: FakeComponent) -> Simulator:  # for mypy: FakeComponent keeps the Simulator protocol
    return c
