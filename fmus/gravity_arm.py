"""Paper B plant: a flexible link with a tip mass under gravity."""

from flexfmu import fmi, models


class GravityArm(fmi.ModelSlave):
    model_class = models.GravityArm
