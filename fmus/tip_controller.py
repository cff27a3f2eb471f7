"""TipController FMU: vibration control of paper B's link for the tip mass it is given (issue 16)."""

from flexfmu import fmi, models


class TipController(fmi.ModelSlave):
    model_class = models.TipController
