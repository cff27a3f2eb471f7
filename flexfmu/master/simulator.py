"""The contract between the co-simulation algorithm and what it steps: a `Simulator`.

An FMI 2.0 FMU (component.Component), an FMI 3.0 one (component3.Fmu3Component) and the tests'
in-memory component (fake.FakeComponent) are each one; so is anything that is to run in a system
(a Model Exchange FMU under an integrator, a DCP slave). The algorithm sees nothing else of them.

Each implementing module holds, for mypy, a function that returns its class as a Simulator: a
class that stops being one fails the type check (CI runs mypy; tests/test_contract.py runs it strict).

A simulator moves values through functions it makes once for a fixed set of variables: a `Reader`
returns their current values, a `Writer` sets them, a `Stepper` makes one communication step.
Those three run on the hot path and raise whatever their call raises; the algorithm turns that into
a ComponentFailure with `failure`, which names the simulator, the call and its time.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

from ..importer.fmu_info import FmuInfo
from ..importer.system import ComponentSpec, Value
from .errors import ComponentFailure

Reader = Callable[[], list[Value]]  # the current values of a fixed list of variables
Writer = Callable[[Sequence[Value]], None]  # set a fixed list of variables to the values given
Stepper = Callable[[float, float], None]  # one communication step from t over h


class Simulator(Protocol):
    """One live component of a system, from instantiation to release."""

    name: str
    info: FmuInfo  # its interface: variables, value references, direct dependencies
    time: float  # the start of its current step: the time a failure names

    def instantiate(self, start_time: float, stop_time: float) -> None:
        """Make the instance and leave it in initialization mode."""

    def exit_initialization(self) -> None:
        """Leave initialization mode: from now on it steps."""

    def reader(self, type_name: str, vrs: Sequence[int]) -> Reader:
        """A Reader of variables `vrs`, all of the FMI 2.0 kind `type_name` (Real, Integer, ...)."""
        ...

    def writer(self, type_name: str, vrs: Sequence[int]) -> Writer:
        """A Writer of variables `vrs`, all of the FMI 2.0 kind `type_name`."""
        ...

    def stepper(self) -> Stepper:
        """Its Stepper."""
        ...

    def read_call(self, type_name: str) -> str:
        """The name of the call a Reader of `type_name` makes (fmi2GetReal, fmi3GetFloat64, ...)."""
        ...

    def set_values(self, values: Mapping[str, Value]) -> None:
        """Set variables by name (parameters, start values, events): not on the hot path."""

    def failure(self, error: Exception, call: str = "FMI call") -> ComponentFailure:
        """The ComponentFailure for `error`, raised by one of its calls (named `call` if `error`
        does not name one)."""
        ...

    def save_state(self) -> bytes:
        """Its state, serialized."""
        ...

    def restore_state(self, data: bytes, position: Mapping[str, Any]) -> None:
        """Set its state to serialized `data`, and its clocks to `position` (clock_position's)."""

    def clock_position(self) -> dict[str, Any]:
        """Where its clocks are, for a saved state (none: empty)."""
        ...

    def release(self) -> None:
        """End the instance as its standard allows. Never raises."""


SimulatorFactory = Callable[[ComponentSpec, bool], Simulator]  # (its spec, logging on) -> a simulator
