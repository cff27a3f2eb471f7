"""IncrementalEncoder FMU: the angle as an incremental encoder's counter reads it (lines, decoding, edge phase)."""

from flexfmu import fmi, models


class IncrementalEncoder(fmi.ModelSlave):
    model_class = models.IncrementalEncoder
