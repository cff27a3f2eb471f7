"""Paper A plant: very flexible arm on an air bearing with a pendulum payload."""

from flexfmu import fmi, models


class PendulumArm(fmi.ModelSlave):
    model_class = models.PendulumArm
