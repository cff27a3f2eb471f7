"""Paper B motor commands and tip hits of experiment types 1 to 3."""

from flexfmu import fmi, models


class Trajectory(fmi.ModelSlave):
    model_class = models.Trajectory
