"""Test-only FMU: passes its input through and fails on demand (used by the failure tests)."""

from flexfmu import fmi
from flexfmu.model import Model
from flexfmu.variables import Variable


class FaultyModel(Model):
    """Gain block that raises, or outputs NaN, from a given time on."""

    variables = (
        Variable("gain", "parameter", 1.0, "", "Output per unit of input"),
        Variable("fail_at", "parameter", 1e9, "s", "Time from which a step raises ValueError"),
        Variable("nan_at", "parameter", 1e9, "s", "Time from which the output is NaN"),
        Variable("fail_initialize", "parameter", False, "", "Raise ValueError in initialization"),
        Variable("u", "input", 0.0, "", "Input"),
        Variable("mode", "input", 0, "", "An Integer input (for type checks); unused"),
        Variable("y", "output", 0.0, "", "gain * u, one step late"),
    )

    def initialize(self, start_time):
        if self.fail_initialize:
            raise ValueError("deliberate failure in initialization")
        self.y = self.gain * self.u

    def step(self, time, step_size):
        if time >= self.fail_at - 1e-12:
            raise ValueError(f"deliberate failure: 100% broken at t={time:g}")
        self.y = float("nan") if time + step_size >= self.nan_at - 1e-12 else self.gain * self.u


class Faulty(fmi.ModelSlave):
    model_class = FaultyModel
