"""UdpGateway FMU: exchanges inputs and outputs with a device over UDP (hardware in the loop)."""

from flexfmu import fmi, models


class UdpGateway(fmi.ModelSlave):
    model_class = models.UdpGateway
