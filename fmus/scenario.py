"""Scenario FMU: time-table signals (steps, ramps, pulses, held values) as outputs."""

from flexfmu import fmi, models


class Scenario(fmi.ModelSlave):
    model_class = models.Scenario
