"""Sensor FMU: sample-and-hold, transport delay, quantization, offset, saturation, seeded noise."""

from flexfmu import fmi, models


class Sensor(fmi.ModelSlave):
    model_class = models.Sensor
