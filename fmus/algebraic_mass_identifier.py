"""Paper B algebraic on-line identifier of the tip mass."""

from flexfmu import fmi, models


class AlgebraicMassIdentifier(fmi.ModelSlave):
    model_class = models.AlgebraicMassIdentifier
