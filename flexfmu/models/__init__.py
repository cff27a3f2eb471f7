"""Plain-Python models of flexfmu's components; each is wrapped by one FMU definition in fmus/."""
from .gravity_arm import GravityArm
from .mass_identifiers import AlgebraicMassIdentifier, LeastSquaresMassIdentifier
from .motor_servo import MotorServo
from .scenario import Scenario
from .sensor import Sensor
from .trajectory import Trajectory

__all__ = ["AlgebraicMassIdentifier", "GravityArm", "LeastSquaresMassIdentifier", "MotorServo", "Scenario",
           "Sensor", "Trajectory"]
