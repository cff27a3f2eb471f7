"""Paper A ESPRIT identifier detecting a lightly damped pole in the critical region."""

from flexfmu import fmi, models


class EspritIdentifier(fmi.ModelSlave):
    model_class = models.EspritIdentifier
