"""Base class of flexfmu's plain-Python models (no FMI in here)."""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, ClassVar

from .variables import Variable, check_interface


class StepDiscarded(Exception):
    """Raised by a model's `step` that could not complete the step for a reason outside the model
    (a device that did not answer): the FMU returns fmi2Discard rather than fmi2Error, as for any
    other exception, and the importer decides (it may retry or stop)."""


class Model:
    """A time-stepped model with declared parameters, inputs and outputs.

    Interface variables are plain attributes named after their `Variable`. The life cycle is:
    set parameters and inputs, `initialize(start_time)` (also computes the initial outputs),
    then repeatedly set inputs and `step(time, step_size)`. Inputs are held constant over a step.
    Models whose outputs have direct feedthrough implement `update_outputs(time)`, which
    recomputes those outputs from the current inputs at `time` without advancing.

    `get_state`/`set_state` cover everything the instance holds (buffers, filter states, random
    generators), so that saving and restoring a state reproduces a run exactly.
    """

    variables: ClassVar[tuple[Variable, ...]] = ()
    # The FMU's DefaultExperiment: how long a run shows what the model does, and the communication
    # step the model is designed for (None: any step). Tools that run an FMU with its defaults
    # (fmpy.simulate_fmu, a container builder) read these.
    default_stop_time: ClassVar[float] = 1.0
    fixed_step: ClassVar[float | None] = None
    # A sampled model (a discrete-time controller or identifier) acts only at its sample instants
    # start + k * sample_period(), and its `step` takes exactly one sample period. Its FMU still
    # takes any communication step: it runs each sample instant the step contains, with the inputs
    # held, and holds its outputs between sample instants (flexfmu/sampling.py).
    sampled: ClassVar[bool] = False
    # Modules the model imports only on some parameter values (not on its defaults): a portable
    # FMU (flexfmu build --portable) bundles what a run on the defaults imports, and these.
    runtime_imports: ClassVar[tuple[str, ...]] = ()
    # Parameter sets, besides the defaults, on which the build initializes the model to store what
    # its precomputed functions return (flexfmu/precompute.py): the settings the papers use.
    precompute_cases: ClassVar[tuple[dict[str, Any], ...]] = ()
    # Whether get_state/set_state can save it (its FMU's canGetAndSetFMUstate): not where what it
    # stands for keeps a state the model cannot reach (a DCP slave: DCP 1.0 has no PDU for it).
    can_save_state: ClassVar[bool] = True
    # A model whose motion is an ODE names here the Real variables that are its continuous states x,
    # and gives dx/dt in `derivatives`: its FMU then offers Model Exchange too (the importer
    # integrates x between communication points; `step` stays the co-simulation's own integrator).
    continuous_states: ClassVar[tuple[str, ...]] = ()

    if TYPE_CHECKING:  # the interface variables are attributes set from `variables`, for the type checker too

        def __getattr__(self, name: str) -> Any: ...

        def __setattr__(self, name: str, value: Any) -> None: ...

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        check_interface(cls.__name__, cls.variables, cls.continuous_states)

    def __init__(self) -> None:
        for v in self.variables:
            setattr(self, v.name, v.start)

    def initialize(self, start_time: float) -> None:
        """Prepare for stepping from `start_time` with the current parameters and inputs."""

    def update_outputs(self, time: float) -> None:
        """Recompute direct-feedthrough outputs from the current inputs at `time`."""

    def step(self, time: float, step_size: float) -> None:
        """Advance from `time` to `time + step_size` with the inputs held."""
        raise NotImplementedError

    def derivatives(self, time: float, inputs_time: float) -> Sequence[float]:
        """dx/dt of the continuous states (in `continuous_states`' order) at `time`, the inputs set
        at `inputs_time` and held since, as over a step from `inputs_time` (a model that
        extrapolates an input within a step does so here too); outputs need not be current."""
        raise NotImplementedError(f"{type(self).__name__} declares no continuous states")

    def terminate(self) -> None:
        """The end of a run: release what the model holds outside itself (a session with a device)."""

    def sample_period(self) -> float:
        """A sampled model's time between sample instants (s): its `sample_time` parameter where it
        has one, else `fixed_step`."""
        period = getattr(self, "sample_time", self.fixed_step)
        if period is None:
            raise TypeError(f"{type(self).__name__} is sampled but declares neither sample_time nor fixed_step")
        return float(period)

    def warn(self, message: str) -> None:
        """Say something its user must be told, without stopping: the FMU logs it with status
        Warning (a master shows it on stderr) after the call in which it was said."""
        self.__dict__.setdefault("_warnings", []).append(message)

    def take_warnings(self) -> Sequence[str]:
        """The warnings said since the last call, now taken."""
        return self.__dict__.pop("_warnings", ())

    def get_state(self) -> dict[str, Any]:
        """A deep copy of everything this instance holds."""
        return copy.deepcopy(self.__dict__)

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state returned by `get_state`."""
        self.__dict__.clear()
        self.__dict__.update(copy.deepcopy(state))

    @classmethod
    def variable(cls, name: str) -> Variable:
        """The declaration of variable `name`."""
        for v in cls.variables:
            if v.name == name:
                return v
        raise KeyError(f"{cls.__name__} has no variable {name!r}")
