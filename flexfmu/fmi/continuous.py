"""What the FMU's binary calls for an FMI 2.0 Model Exchange instance (runtime2.c's fmi2SetTime,
fmi2SetContinuousStates, fmi2GetDerivatives and the event calls): a `ModelExchangeInstance`.

The model's `continuous_states` are the FMU's continuous states x and `derivatives` its dx/dt;
the importer integrates x, sets it and the time, and reads the outputs, which follow x, the inputs
and the time (the model's `update_outputs`). The model is told when the inputs were last set: it
holds them from there, as over a co-simulation step from that time. A flexfmu model has no event indicators and no time
events: its Event Mode has nothing to update. An exception of the model's code is logged with
status Error, naming the instance, the FMI call and the time, and the call returns Error.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from .instance import Instance
from .slave import ModelSlave, fmi_call

F = TypeVar("F", bound=Callable[..., Any])


def _zeros(instance: ModelExchangeInstance) -> list[float]:
    return [0.0] * len(instance.states)


def _guarded(call: str, fallback: Callable[..., Any]) -> Callable[[F], F]:
    """The slave's guard (slave.fmi_call) over a method of the Instance."""
    return fmi_call(call, fallback, slave_of=lambda instance: instance.slave)


class ModelExchangeInstance(Instance):
    """One Model Exchange instance of a ModelSlave class whose model declares continuous states."""

    def __init__(self, slave_class: type[ModelSlave], instance_name: str, resources: str, visible: bool) -> None:
        self.states = slave_class.model_class.continuous_states
        if not self.states:
            raise ValueError(
                f"{slave_class.model_class.__name__} declares no continuous states: this FMU is for "
                "co-simulation only (no Model Exchange)"
            )
        super().__init__(slave_class, instance_name, resources, visible)
        self._outputs_follow_states()

    def _outputs_follow_states(self) -> None:
        self.slave._has_feedthrough = True  # the outputs are recomputed whenever x, t or an input changed

    def reset(self) -> None:
        super().reset()
        self._outputs_follow_states()

    # -- continuous time ---------------------------------------------------------------------------
    def set_time(self, time: float) -> None:
        self.slave._time = float(time)
        self.slave._stale = True

    @_guarded("fmi2SetContinuousStates", lambda instance, values: None)
    def set_continuous_states(self, values: Sequence[float]) -> None:
        if len(values) != len(self.states):
            raise ValueError(f"{len(values)} states given, the FMU has {len(self.states)}: {', '.join(self.states)}")
        for name, value in zip(self.states, values):
            setattr(self.slave.model, name, float(value))
        self.slave._stale = True

    @_guarded("fmi2GetContinuousStates", _zeros)
    def get_continuous_states(self) -> list[float]:
        if self.slave._initializing:  # initialization computes x: from the model's initialize
            self.slave._refresh()
        return [float(getattr(self.slave.model, name)) for name in self.states]

    @_guarded("fmi2GetDerivatives", _zeros)
    def get_derivatives(self) -> list[float]:
        slave = self.slave
        got = [float(x) for x in slave.model.derivatives(slave._time, slave._inputs_time)]
        if len(got) != len(self.states):
            raise ValueError(f"derivatives() gave {len(got)} values for {len(self.states)} states")
        return got

    def get_nominals(self) -> list[float]:
        return [1.0] * len(self.states)

    def get_event_indicators(self) -> list[float]:
        return []

    def completed_integrator_step(self) -> list[bool]:
        """[enter Event Mode, terminate the simulation]: neither, ever."""
        return [False, False]

    # -- events ------------------------------------------------------------------------------------
    def enter_event_mode(self) -> None:
        """Nothing to do: the model has no discrete states of its own."""

    def enter_continuous_time_mode(self) -> None:
        """Nothing to do: the model has no discrete states of its own."""

    def new_discrete_states(self) -> list[Any]:
        """fmi2EventInfo: no further update, no termination, nominals and values unchanged, no time
        event."""
        return [False, False, False, False, False, 0.0]
