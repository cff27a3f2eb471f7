"""Paper A frequency-shaped LQG end-point controller with a bank of designs."""

from flexfmu import fmi, models


class LqgController(fmi.ModelSlave):
    model_class = models.LqgController
