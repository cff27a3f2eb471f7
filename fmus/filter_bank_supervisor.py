"""Paper A self-tuning supervisor identifying the pendulum with a bank of Kalman filters from its let-go."""

from flexfmu import fmi, models


class FilterBankSupervisor(fmi.ModelSlave):
    model_class = models.FilterBankSupervisor
