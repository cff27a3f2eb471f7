"""Paper A self-tuning supervisor mapping the critical pole to a pendulum length."""

from flexfmu import fmi, models


class Supervisor(fmi.ModelSlave):
    model_class = models.Supervisor
