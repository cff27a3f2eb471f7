"""Paper B least-squares identifier of the tip mass, optionally prefiltered."""

from flexfmu import fmi, models


class LeastSquaresMassIdentifier(fmi.ModelSlave):
    model_class = models.LeastSquaresMassIdentifier
