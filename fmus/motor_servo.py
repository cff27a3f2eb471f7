"""Paper B base motor under position control, loaded by the link."""

from flexfmu import fmi, models


class MotorServo(fmi.ModelSlave):
    model_class = models.MotorServo
