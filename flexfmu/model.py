"""Base class of flexfmu's plain-Python models (no FMI in here)."""
from __future__ import annotations

import copy
from typing import Any, ClassVar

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
    # step the model is designed for (None: it takes any step). Tools that run an FMU with its
    # defaults (fmpy.simulate_fmu, a container builder) read these.
    default_stop_time: ClassVar[float] = 1.0
    fixed_step: ClassVar[float | None] = None
    # False: the model takes no other step than `fixed_step` (it raises): the FMU declares
    # canHandleVariableCommunicationStepSize="false", and a master ends a run on that step's grid.
    variable_step: ClassVar[bool] = True
    # Modules the model imports only on some parameter values (not on its defaults): a portable
    # FMU (flexfmu build --portable) bundles what a run on the defaults imports, and these.
    runtime_imports: ClassVar[tuple[str, ...]] = ()
    # Parameter sets, besides the defaults, on which the build initializes the model to store what
    # its precomputed functions return (flexfmu/precompute.py): the settings the papers use.
    precompute_cases: ClassVar[tuple[dict[str, Any], ...]] = ()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        check_interface(cls.__name__, cls.variables)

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
