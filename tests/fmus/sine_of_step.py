"""Test-only FMU with the variables of DCPLib's example slave (value references 1 and 2): y = sin(k + a)
at its k-th step, so that DCPLib's example master can drive it served by `flexfmu device --protocol dcp`."""

import math

from flexfmu import fmi
from flexfmu.model import Model
from flexfmu.variables import Variable


class SineOfStepModel(Model):
    """y = sin(k + a), k the steps made so far (DCPLib's example: sin(step + a))."""

    variables = (
        Variable("steps_made", "parameter", 0, "", "Steps made before the start (value reference 0)"),
        Variable("y", "output", 0.0, "", "sin(k + a)", depends_on=("a",)),
        Variable("a", "input", 0.0, "", "The phase added to the step count"),
    )

    def initialize(self, start_time):
        self._k = int(self.steps_made)
        self.update_outputs(start_time)

    def update_outputs(self, time):
        self.y = math.sin(self._k + self.a)

    def step(self, time, step_size):
        self._k += 1


class SineOfStep(fmi.ModelSlave):
    model_class = SineOfStepModel
