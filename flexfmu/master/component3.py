"""One running FMI 3.0 co-simulation FMU instance through fmpy's FMU3Slave: the rules of the base
both versions share (component.FmuComponent: failures, messages, value calls, release) with FMI
3.0's calls. The algorithm
moves each variable as its FMI 2.0 kind (Real, Integer, Boolean, String); this component reads and
writes it as its own FMI 3.0 type (Float64, Int32, Float32, UInt8, ...).

An FMU with input clocks (fmu_info.ClockInfo: time-based, periodic) is instantiated with event
mode, and its clocks tick at the start of the steps they fall on: a step that ends where a clock
ticks is followed by fmi3EnterEventMode and fmi3SetClock, so that the inputs of that instant are
set and its outputs read in Event Mode, with the clock ticking (FMI 3.0: clocked outputs change
there only); the next step starts with fmi3UpdateDiscreteStates (until no further update is
needed) and fmi3EnterStepMode. A clock whose ticks would fall inside
a step stops the run at initialization with the step to give instead.

Event mode is not the master's choice: `EVENT_MODE_CLAUSE` (FMI 3.0.2, section 2.3.1, on the
argument `eventModeUsed` of fmi3InstantiateCoSimulation). So an FMU with clocks is never instantiated without it, even where every clock is periodic and falls on a
communication point (our own FMUs would tick themselves then, but another tool's need not). What a
tick costs is kept down instead: only the FMUs that tick at a step enter Event Mode, their calls go
straight to the FMU through ctypes with their arguments made once, and our runtime keeps the modes
in C (runtime3.c: entering and leaving Event Mode calls no Python)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from ctypes import POINTER, byref, c_size_t, c_void_p
from typing import Any

from fmpy.fmi3 import (
    FMU3Slave,
    fmi3Boolean,
    fmi3Clock,
    fmi3Float64,
    fmi3Int32,
    fmi3IntervalQualifier,
    fmi3ValueReference,
)

from .component import FmuComponent, check
from .errors import ComponentFailure
from .simulator import Reader, Simulator, Stepper, Writer

# the types with a buffered fast path (ctypes arrays allocated once per reader or writer)
_BUFFERED = {"Float64": fmi3Float64, "Int32": fmi3Int32, "Boolean": fmi3Boolean}
# an FMI 3.0 enumeration's values are Int64s (fmi3GetInt64, fmi3SetInt64)
_CALLED_AS = {"Enumeration": "Int64"}
EVENT_MODE_CLAUSE = 'FMI 3.0.2, 2.3.1, fmi3InstantiateCoSimulation: "For FMUs that have clocks, `eventModeUsed = fmi3True` is required."'
_UPDATES = 100  # fmi3UpdateDiscreteStates calls at one instant before the FMU is deemed not to settle


class Fmu3Component(FmuComponent):
    """A live FMI 3.0 co-simulation instance of a component of the system."""

    PREFIX = "fmi3"
    _STATE_CALLS = ("fmi3GetFMUState", "fmi3SerializeFMUState", "fmi3DeserializeFMUState", "fmi3SetFMUState")

    def _logger3(self, env: Any, status: int, category: bytes, message: bytes) -> None:
        self._logger(env, b"", status, category, message)

    def instantiate(self, start_time: float, stop_time: float) -> None:
        info = self.info
        self._slave = self._load(FMU3Slave)
        self.time = start_time
        slave: Any = self._slave
        event_mode = bool(info.clocks)
        self._call("fmi3InstantiateCoSimulation", slave.instantiate, False, True, event_mode, False, self._logger3)
        self._call("fmi3EnterInitializationMode", slave.enterInitializationMode, None, start_time, stop_time)

    def exit_initialization(self) -> None:
        super().exit_initialization()
        self._stepping = True
        self._steps = 0  # steps made: the clocks' ticks are counted in them
        self._ticker: tuple[Callable[[list[int]], None], Callable[[], None]] | None = None  # made at the first tick
        self._schedule = self._clock_schedule()  # (value reference, steps between ticks, first tick's step)
        self._in_event_mode = bool(self._schedule)  # initialization ends in Event Mode, at the start time
        if self._in_event_mode:
            self._set_clocks(self._ticking(0))

    def _clock_schedule(self) -> list[tuple[int, int, int]]:
        """Each clock's ticks in steps of this component; a clock off its step grid is refused."""
        step, schedule = float(self.spec.step), []
        for clock in self.info.clocks:
            interval = clock.interval
            if interval is None:  # fixed: known once initialized
                intervals, qualifiers = (fmi3Float64 * 1)(), (fmi3IntervalQualifier * 1)()
                vr = (fmi3ValueReference * 1)(clock.vr)
                self._call("fmi3GetIntervalDecimal", self._live().getIntervalDecimal, vr, intervals, qualifiers)
                interval = intervals[0] if qualifiers[0] != 0 else None  # 0: fmi3IntervalNotYetKnown
            every, first = (interval or 0.0) / step, clock.shift / step
            finite = math.isfinite(every) and math.isfinite(first)
            if not (interval and interval > 0 and finite and _whole(every) and _whole(first)):
                raise ComponentFailure(
                    self.name,
                    "fmi3GetIntervalDecimal",
                    self.time,
                    "Error",
                    f"its clock {clock.name!r} ticks every {interval} s from {clock.shift:.9g} s and its step is "
                    f"{step:.9g} s: a tick would fall inside a step; give the component a step that divides both",
                )
            schedule.append((clock.vr, round(every), round(first)))
        return schedule

    def _set_clocks(self, ticking: list[int]) -> None:
        """In Event Mode, where a step starts at a tick: set the clocks that tick there, before the
        algorithm moves that instant's values (so that the outputs read are the instant's)."""
        if ticking:
            self._clock_calls()[0](ticking)

    def _tick(self) -> None:
        """At the start of a step in Event Mode: update the discrete states (the ticked clocks' sample
        instants), then enter Step Mode."""
        self._clock_calls()[1]()
        self._in_event_mode = False

    def _clock_calls(self) -> tuple[Callable[[list[int]], None], Callable[[], None]]:
        if self._ticker is None:
            self._ticker = self._make_ticker()
        return self._ticker

    def _make_ticker(self) -> tuple[Callable[[list[int]], None], Callable[[], None]]:
        """(set these clocks, settle and enter Step Mode): `_set_clocks`' and `_tick`'s calls, bare
        (component.py) with their arguments made once: a sampled component ticks on every step of its period."""
        flag, real = POINTER(fmi3Boolean), POINTER(fmi3Float64)
        set_clock = self._bound("fmi3SetClock", (c_void_p, POINTER(fmi3ValueReference), c_size_t, POINTER(fmi3Clock)))
        update = self._bound("fmi3UpdateDiscreteStates", (c_void_p, flag, flag, flag, flag, flag, real))
        enter_step = self._bound("fmi3EnterStepMode", (c_void_p,))
        instance = c_void_p(self._live().component)
        flags, next_time = [fmi3Boolean() for _ in range(5)], fmi3Float64()
        refs = [byref(x) for x in (*flags, next_time)]
        need_update, terminate = flags[0], flags[1]
        clocks: dict[tuple[int, ...], tuple[Any, c_size_t, Any]] = {}

        def set_clocks(ticking: list[int]) -> None:
            key = tuple(ticking)
            if key not in clocks:
                n = len(key)
                clocks[key] = ((fmi3ValueReference * n)(*key), c_size_t(n), (fmi3Clock * n)(*[True] * n))
            check("fmi3SetClock", set_clock(instance, *clocks[key]))

        def settle() -> None:
            for _ in range(_UPDATES):
                check("fmi3UpdateDiscreteStates", update(instance, *refs))
                if terminate.value:
                    raise RuntimeError("the FMU asked to end the simulation (terminateSimulation)")
                if not need_update.value:
                    break
            else:
                raise RuntimeError(f"its discrete states still needed an update after {_UPDATES} calls")
            check("fmi3EnterStepMode", enter_step(instance))

        return set_clocks, settle

    # -- a run's state (snapshot.py): the FMU's, and where its clocks are ----------------------------
    def clock_position(self) -> dict[str, Any]:
        return {"steps": self._steps, "event_mode": self._in_event_mode} if self.info.clocks else {}

    def restore_state(self, data: bytes, position: Mapping[str, Any]) -> None:
        """The FMU state set in Step Mode (left from initialization's Event Mode with no clock
        ticked), then the saved mode and step count."""
        slave = self._live()
        if self._in_event_mode:
            self._call("fmi3UpdateDiscreteStates", slave.updateDiscreteStates)
            self._call("fmi3EnterStepMode", slave.enterStepMode)
            self._in_event_mode = False
        super().restore_state(data, position)
        if self.info.clocks:
            self._steps = int(position["steps"])
            if position["event_mode"]:
                self._call("fmi3EnterEventMode", slave.enterEventMode)
                self._in_event_mode = True
                self._set_clocks(self._ticking(self._steps))

    def _ticking(self, m: int) -> list[int]:
        """The clocks that tick at the start of step `m`."""
        return [vr for vr, every, first in self._schedule if m >= first and (m - first) % every == 0]

    def release(self) -> None:
        """As the FMI 2.0 component's, but FMI 3.0 allows fmi3Terminate only once initialized: an
        instance still in initialization mode is only freed."""
        if not getattr(self, "_stepping", False):
            self._worst = max(self._worst, 3)  # no fmi3Terminate
        super().release()

    def _types(self, vrs: Sequence[int]) -> list[str]:
        """The FMI 3.0 type each of `vrs` is read and written as (fmi3Get<type>, fmi3Set<type>)."""
        by_vr = {v.vr: _CALLED_AS.get(v.fmi_type, v.fmi_type) for v in self.info.variables.values()}
        return [by_vr[vr] for vr in vrs]

    def _value_call(self, direction: str, kind: str) -> tuple[str, Any, bool] | None:
        return (f"fmi3{direction}{kind}", _BUFFERED[kind], True) if kind in _BUFFERED else None

    def _set_kind(self, type_name: str, fmi_type: str) -> str:
        return _CALLED_AS.get(fmi_type, fmi_type)

    def read_call(self, type_name: str) -> str:
        return "fmi3GetFloat64" if type_name == "Real" else f"fmi3Get{type_name}"

    def reader(self, type_name: str, vrs: Sequence[int]) -> Reader:
        """A function returning the current values of variables `vrs` (all of the FMI 2.0 kind `type_name`)."""
        types = self._types(vrs)
        if len(set(types)) > 1:  # mixed FMI 3.0 types of one kind: one call per variable
            getters = [(getattr(self._live(), f"get{t}"), [vr]) for t, vr in zip(types, vrs)]
            return lambda: [get(one)[0] for get, one in getters]
        return self._reader_of(types[0] if types else "Float64", vrs)

    def writer(self, type_name: str, vrs: Sequence[int]) -> Writer:
        """A function setting variables `vrs` (all of the FMI 2.0 kind `type_name`) to the values given."""
        types = self._types(vrs)
        if len(set(types)) > 1:
            setters = [(getattr(self._live(), f"set{t}"), [vr]) for t, vr in zip(types, vrs)]

            def write_each(values: Sequence[Any]) -> None:
                for (put, one), value in zip(setters, values):
                    put(one, [value])

            return write_each
        return self._writer_of(types[0] if types else "Float64", vrs)

    def stepper(self) -> Stepper:
        """A function doing fmi3DoStep(t, h) (noSetFMUStatePriorToCurrentPoint true); with clocks,
        the tick at its start before and Event Mode after, where the next step starts at a tick."""
        plain = self._plain_stepper()
        if not self.info.clocks:
            return plain
        enter_event_mode = self._bound("fmi3EnterEventMode", (c_void_p,))
        instance = c_void_p(self._live().component)

        def do_step_ticked(t: float, h: float) -> None:
            if self._in_event_mode:
                self._tick()
            plain(t, h)
            self._steps += 1
            ticking = self._ticking(self._steps)
            if ticking:
                check("fmi3EnterEventMode", enter_event_mode(instance))
                self._in_event_mode = True
                self._set_clocks(ticking)

        return do_step_ticked

    def _plain_stepper(self) -> Stepper:
        flag, real = POINTER(fmi3Boolean), POINTER(fmi3Float64)
        call = self._bound("fmi3DoStep", (c_void_p, fmi3Float64, fmi3Float64, fmi3Boolean, flag, flag, flag, real))
        instance, time, step, no_prior = (
            c_void_p(self._live().component),
            fmi3Float64(),
            fmi3Float64(),
            fmi3Boolean(True),
        )
        event, terminate, early, last = fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64()
        refs = (byref(event), byref(terminate), byref(early), byref(last))

        def do_step(t: float, h: float) -> None:
            time.value, step.value = t, h
            check("fmi3DoStep", call(instance, time, step, no_prior, *refs))

        return do_step


def _whole(x: float) -> bool:
    return abs(x - round(x)) <= 1e-9 * max(1.0, abs(x))


def _is_a_simulator(c: Fmu3Component) -> Simulator:  # for mypy: Fmu3Component keeps the Simulator protocol
    return c
