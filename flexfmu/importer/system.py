"""A validated description of a co-simulation system, parsed once and then only read.

Times of the step grid are exact fractions of a second: every component steps on an integer
number of base ticks, so a 60 Hz and a 500 Hz component share a grid (tick 1/3000 s) that never
drifts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

from .fmu_info import FmuInfo

Value = float | int | bool | str
Ref = tuple[str, str]  # (component, variable)
INT32 = (-(2**31), 2**31 - 1)  # an FMI 2.0 Integer


def convert(value: Any, type_name: str) -> Value:
    """A parameter value given as text or a Python value, as the Python type of an FMI type."""
    if type_name == "Real":
        x = float(value)
        if not math.isfinite(x):
            raise ValueError(f"{value!r} is not a finite number")
        return x
    if type_name in ("Integer", "Enumeration"):
        if isinstance(value, float) and not value.is_integer():
            raise ValueError(f"{value!r} is not an integer")
        number = int(value) if not isinstance(value, str) else int(value.strip())
        if not INT32[0] <= number <= INT32[1]:
            raise ValueError(f"{value!r} does not fit an FMI Integer (32 bits: {INT32[0]} to {INT32[1]})")
        return number
    if type_name == "Boolean":
        if isinstance(value, str):
            v = value.strip().lower()
            if v not in ("true", "false", "1", "0"):
                raise ValueError(f"{value!r} is not a Boolean (true, false, 1 or 0)")
            return v in ("true", "1")
        return bool(value)
    return str(value)


@dataclass(frozen=True, kw_only=True)
class Solver:
    """How the master integrates a Model Exchange component (fx:Solver): CVode, its relative
    tolerance and its largest step (None: a fiftieth of the run)."""

    name: str = "CVode"
    relative_tolerance: float = 1e-5
    max_step: float | None = None


@dataclass(frozen=True, kw_only=True)
class ComponentSpec:
    name: str
    source: Path
    info: FmuInfo
    step: Fraction  # communication step, s
    parameters: dict[str, Value]  # parameters and unconnected-input start values to set
    where: str  # "Component 'arm' (line 12)", for messages
    solver: Solver | None = None  # Model Exchange: its integrator (none: co-simulation)


@dataclass(frozen=True, kw_only=True)
class ConnectionSpec:
    source: Ref
    target: Ref
    factor: float = 1.0
    offset: float = 0.0
    where: str = ""


@dataclass(frozen=True, kw_only=True)
class Event:
    """At `time`, write `value` to `target` (a tunable parameter or an unconnected input)."""

    time: float
    target: Ref
    value: Value
    where: str = ""


@dataclass(kw_only=True)
class SystemDescription:
    path: Path
    name: str
    start_time: float
    stop_time: float
    base_step: Fraction
    components: dict[str, ComponentSpec]
    connections: list[ConnectionSpec]
    events: list[Event] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    algorithm: str = "gauss-seidel"  # or "jacobi"
    parameter_files: list[Path] = field(default_factory=list)  # the .ssv files its bindings read
    plot: tuple[str, ...] = ()  # the axes of its default plot (fx:Plot): 'component.variable', 'a.x+b.y'
    plot_degrees: bool = False  # that plot shows angles in degrees
    # the folder an .ssp archive was extracted into (its FMUs and files), while the system is loaded:
    # removed by close(), at the end of a `with`, or when the last description holding it is collected
    extracted: Any = field(default=None, repr=False, compare=False)

    def inputs(self) -> tuple[Path, ...]:
        """Every file a run of it reads: the system file, its parameter files and its FMUs (which
        no output of a run or an export may overwrite)."""
        return (self.path, *self.parameter_files, *(c.source for c in self.components.values()))

    def close(self) -> None:
        """Remove the system's temporary files (an archive's extraction); it cannot run after."""
        if self.extracted is not None:
            self.extracted.cleanup()

    def __enter__(self) -> SystemDescription:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def decimation(self, component: str) -> int:
        """Base ticks per communication step of `component`."""
        return int(self.components[component].step / self.base_step)

    def connected_inputs(self) -> set[Ref]:
        return {c.target for c in self.connections}
