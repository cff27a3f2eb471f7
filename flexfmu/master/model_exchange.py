"""A Model Exchange FMU (FMI 2.0 or 3.0) as a component of the system: the master integrates it
between communication points.

The integrator is CVode (SUNDIALS' BDF with root finding), through fmpy's CVodeSolver, which fmpy
bundles and its own `simulate_fmu` uses: a stiff, variable-step solver that locates the zero
crossings of the event indicators, the standard's state events, and the same integrator as fmpy's
answer that the tests compare with. Its relative tolerance and largest step are the component's
fx:Solver's, by default fmpy's (1e-5; a fiftieth of the run).

A communication step from t over h runs the standard's Continuous-Time Mode, from event to event:
- the solver steps to t + h, or to the FMU's next time event if that comes first, and stops at a
  state event (a root of an event indicator);
- after each solver step, fmi2CompletedIntegratorStep where the FMU asks for it (a step event);
- at a time, state or step event: Event Mode, the discrete states updated until the FMU needs no
  further update (event iteration), Continuous-Time Mode again, and the solver restarted there.
The inputs are held over the step, as for co-simulation components; the solver restarts at a step
whose inputs changed, where the right-hand side may jump.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from fmpy.fmi2 import FMU2Model
from fmpy.fmi3 import FMU3Model

from ..importer.system import Solver
from .component import Component, FmuComponent
from .component3 import Fmu3Component
from .simulator import Simulator, Stepper, Writer

MAX_STEP_FRACTION = 50  # the solver's largest step: the run's length over this (fmpy's default)
_UPDATES = 100  # event iterations at one instant before the FMU is deemed not to settle


class _HeldInputs:
    """fmpy's solver applies inputs at the times it evaluates; ours are held over the step, set by
    the algorithm before it."""

    def apply(self, *args: Any, **kwargs: Any) -> None:
        return None


class _Integrated(FmuComponent):
    """The Model Exchange state machine over an FMU's continuous states; the version's class
    (below) gives instantiation and the names of the discrete-state update."""

    _start: float  # the run's start and stop time (instantiate)
    _stop: float
    _next_event: float = math.inf  # the FMU's next time event (inf: none)

    def _update_discrete_states(self) -> tuple[bool, bool, bool, float]:
        """(update needed again, terminate, next time event defined, its time)."""
        raise NotImplementedError

    def _derivatives(self) -> Any:
        raise NotImplementedError

    def _settle(self) -> None:
        """Event iteration: update the discrete states until no further update is needed."""
        for _ in range(_UPDATES):
            again, terminate, defined, at = self._update_discrete_states()
            if terminate:
                raise RuntimeError("the FMU asked to end the simulation (terminateSimulation)")
            if not again:
                self._next_event = at if defined else math.inf
                return
        raise RuntimeError(f"its discrete states still needed an update after {_UPDATES} calls")

    def exit_initialization(self) -> None:
        from fmpy.sundials import CVodeSolver

        slave = self._live()
        self._call(f"{self.PREFIX}ExitInitializationMode", slave.exitInitializationMode)
        self._call("event iteration", self._settle)
        self._call(f"{self.PREFIX}EnterContinuousTimeMode", slave.enterContinuousTimeMode)
        self._initialized = True
        info, given = self.info, self.spec.solver or Solver()
        self._solver = CVodeSolver(
            nx=info.states,
            nz=info.event_indicators,
            get_x=slave.getContinuousStates,
            set_x=slave.setContinuousStates,
            get_dx=self._derivatives(),
            get_z=slave.getEventIndicators,
            get_nominals=slave.getNominalsOfContinuousStates,
            set_time=slave.setTime,
            input=_HeldInputs(),
            startTime=self.time,
            maxStep=given.max_step or (self._stop - self._start) / MAX_STEP_FRACTION,
            relativeTolerance=given.relative_tolerance,
        )
        self._inputs_set = False

    def writer(self, type_name: str, vrs: Sequence[int]) -> Writer:
        write = super().writer(type_name, vrs)
        last: list[Any] = []

        def write_and_note(values: Sequence[Any]) -> None:
            write(values)
            if list(values) != last:  # the right-hand side changed: the solver starts afresh
                last[:] = values
                self._inputs_set = True

        return write_and_note

    def stepper(self) -> Stepper:
        def do_step(t: float, h: float) -> None:
            self._integrate(t, t + h)

        return do_step

    def _integrate(self, t: float, end: float) -> None:
        slave, solver, time = self._live(), self._solver, t
        if self._inputs_set:  # the right-hand side may jump here: the solver starts afresh
            solver.reset(time)
            self._inputs_set = False
        while time < end and not math.isclose(time, end, rel_tol=1e-12, abs_tol=1e-12):
            target = min(end, self._next_event)
            time_event = math.isclose(target, self._next_event, rel_tol=1e-12, abs_tol=1e-12)
            state_event, _, time = solver.step(time, target)
            slave.setTime(time)
            step_event = False
            if self.info.needs_completed_integrator_step:
                step_event, terminate = slave.completedIntegratorStep()
                if terminate:
                    raise RuntimeError("the FMU asked to end the simulation (terminateSimulation)")
            if time_event or state_event or step_event:
                self.time = time  # where a failure of the event's calls is said to be
                self._call(f"{self.PREFIX}EnterEventMode", slave.enterEventMode)
                self._call("event iteration", self._settle)
                self._call(f"{self.PREFIX}EnterContinuousTimeMode", slave.enterContinuousTimeMode)
                solver.reset(time)
        self.time = end

    def restore_state(self, data: bytes, position: Mapping[str, Any]) -> None:
        super().restore_state(data, position)
        self._solver.reset(self.time)


class ModelExchange2(_Integrated, Component):
    """A live FMI 2.0 Model Exchange instance."""

    _FMU = FMU2Model

    def instantiate(self, start_time: float, stop_time: float) -> None:
        self._start, self._stop = start_time, stop_time
        super().instantiate(start_time, stop_time)

    def _update_discrete_states(self) -> tuple[bool, bool, bool, float]:
        again, terminate, _, _, defined, at = self._live().newDiscreteStates()
        return again, terminate, defined, at

    def _derivatives(self) -> Any:
        return self._live().getDerivatives


class ModelExchange3(_Integrated, Fmu3Component):
    """A live FMI 3.0 Model Exchange instance."""

    def instantiate(self, start_time: float, stop_time: float) -> None:
        self._start, self._stop, self.time = start_time, stop_time, start_time
        self._slave = self._load(FMU3Model)
        self._call("fmi3InstantiateModelExchange", self._slave.instantiate, False, True, self._logger3)
        self._call("fmi3EnterInitializationMode", self._slave.enterInitializationMode, None, start_time, stop_time)

    def exit_initialization(self) -> None:
        _Integrated.exit_initialization(self)
        self._stepping, self._in_event_mode = True, False  # initialized: fmi3Terminate is allowed

    def _update_discrete_states(self) -> tuple[bool, bool, bool, float]:
        again, terminate, _, _, defined, at = self._live().updateDiscreteStates()
        return again, terminate, defined, at

    def _derivatives(self) -> Any:
        return self._live().getContinuousStateDerivatives


def _is_a_simulator(c: ModelExchange2) -> Simulator:  # for mypy: each keeps the Simulator protocol
    return c


def _is_one_too(c: ModelExchange3) -> Simulator:
    return c
