"""The FMI 3.0 instance (flexfmu/packaging/runtime3.c): instance.py's, with time and the sample clock.

An FMI 3.0 FMU built by `flexfmu build --fmi 3` carries the same entry module and ModelSlave as
the FMI 2.0 one; only its binary and modelDescription.xml differ. The value reference after the
model's variables is `time`, the independent variable FMI 3.0 requires
(flexfmu/packaging/model_description3.py), and a sampled model's `sample_clock` follows it.

Event mode (an instance made with eventModeUsed, of a sampled model): at a tick of `sample_clock`
the importer enters Event Mode and sets the clock, which opens the sample instant
(`ModelSlave.open_sample`): the outputs read then are the instant's, following the inputs set in
Event Mode. fmi3UpdateDiscreteStates runs the instant's update (`ModelSlave.run_sample`); its
outputs are then the instant's until the next tick, and fmi3DoStep only advances time: with event mode,
clocked variables change at ticks in Event Mode only, as FMI 3.0 gives it. A sample instant the
importer did not tick (an importer that asks for event mode and never sets clocks, as fmpy 0.3.32's
simulate_fmu(use_event_mode=True)) is passed over, with a warning. Without event mode
(eventModeUsed false) the FMU ticks its clock itself: fmi3DoStep runs the sample instants of
the step, as the FMI 2.0 build does.

The runtime keeps the modes and refuses the calls a mode does not allow: fmi3EnterEventMode,
fmi3EnterStepMode and an fmi3UpdateDiscreteStates with no clock set never call in here.
"""

from __future__ import annotations

from collections.abc import Sequence

from .instance import Instance as BaseInstance
from .slave import CALLS_FMI3, ModelSlave


class Instance(BaseInstance):
    """One FMI 3.0 co-simulation instance of a ModelSlave class."""

    def __init__(
        self,
        slave_class: type[ModelSlave],
        instance_name: str,
        resources: str,
        visible: bool,
        event_mode_used: bool = False,
    ) -> None:
        sampled = slave_class.model_class.sampled
        if event_mode_used and not sampled:
            raise ValueError(
                "this FMU has no event mode (hasEventMode is false: its model is not sampled): "
                "instantiate it with eventModeUsed false"
            )
        super().__init__(slave_class, instance_name, resources, visible)
        self.time_ref = len(self.slave.vars)
        self.clock_ref = self.time_ref + 1 if sampled else None
        self.event_mode_used = event_mode_used
        self.slave.ticks_only = event_mode_used
        self.slave.calls = CALLS_FMI3

    # -- values ------------------------------------------------------------------------------------
    def get_float64(self, vrs: Sequence[int]) -> list[float]:
        if self.time_ref not in vrs:
            return self.slave.get_real(list(vrs))
        return [float(self.slave._time) if vr == self.time_ref else self.slave.get_real([vr])[0] for vr in vrs]

    def get_int32(self, vrs: Sequence[int]) -> list[int]:
        return self.slave.get_integer(list(vrs))

    def get_boolean(self, vrs: Sequence[int]) -> list[bool]:
        return self.slave.get_boolean(list(vrs))

    def get_string(self, vrs: Sequence[int]) -> list[str]:
        return self.slave.get_string(list(vrs))

    def set_float64(self, vrs: Sequence[int], values: list[float]) -> None:
        if self.time_ref in vrs:
            raise ValueError(f"valueReference {self.time_ref} is time, the independent variable: it cannot be set")
        self.slave.set_real(list(vrs), values)

    def set_int32(self, vrs: Sequence[int], values: list[int]) -> None:
        self.slave.set_integer(list(vrs), values)

    def set_boolean(self, vrs: Sequence[int], values: list[bool]) -> None:
        self.slave.set_boolean(list(vrs), values)

    def set_string(self, vrs: Sequence[int], values: list[str]) -> None:
        self.slave.set_string(list(vrs), values)

    # -- event mode and the sample clock --------------------------------------------------------
    def _check_clock(self, vrs: Sequence[int], what: str) -> None:
        if self.clock_ref is None:
            raise ValueError(f"{what}: this FMU has no clocks")
        for vr in vrs:
            if vr != self.clock_ref:
                raise ValueError(f"{what}: valueReference {vr} is not a clock (sample_clock is {self.clock_ref})")

    def set_clock(self, vrs: Sequence[int], values: list[bool]) -> bool:
        """In Event Mode (the runtime keeps the modes): whether a tick opened the sample instant,
        which fmi3UpdateDiscreteStates then runs (its outputs follow its inputs until then)."""
        self._check_clock(vrs, "fmi3SetClock")
        return any(values) and self.slave.open_sample(self.slave._time)

    def get_clock(self, vrs: Sequence[int]) -> list[bool]:
        self._check_clock(vrs, "fmi3GetClock")
        raise ValueError("fmi3GetClock: sample_clock is an input clock, set by the importer, not read")

    def update_discrete_states(self) -> tuple[bool, bool, bool, float]:
        """Run the sample instant a tick opened (the runtime calls this only then; a failed instant
        has logged its error, which makes the call's status): (discreteStatesNeedUpdate,
        terminateSimulation, nextEventTimeDefined, nextEventTime)."""
        self.slave.run_sample(self.slave._time)
        return False, False, False, 0.0

    def get_interval_decimal(self, vrs: Sequence[int]) -> list[tuple[float, int]]:
        """Each clock's interval and its qualifier (fmi3IntervalChanged: known, from its parameters)."""
        self._check_clock(vrs, "fmi3GetIntervalDecimal")
        return [(self.slave.model.sample_period(), 2) for _ in vrs]

    def get_shift_decimal(self, vrs: Sequence[int]) -> list[float]:
        self._check_clock(vrs, "fmi3GetShiftDecimal")
        return [0.0 for _ in vrs]

    # -- life cycle --------------------------------------------------------------------------------
    def reset(self) -> None:
        super().reset()
        self.slave.ticks_only, self.slave.calls = self.event_mode_used, CALLS_FMI3
