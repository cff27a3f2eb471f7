"""DcpGateway FMU: drives a DCP 1.0 slave as its master (hardware in the loop, or another tool's slave)."""

from flexfmu import fmi, models


class DcpGateway(fmi.ModelSlave):
    model_class = models.DcpGateway
