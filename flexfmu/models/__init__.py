"""Plain-Python models of flexfmu's components; each is wrapped by one FMU definition in fmus/."""
from .esprit_identifier import EspritIdentifier
from .gravity_arm import GravityArm
from .lqg_controller import LqgController
from .mass_identifiers import AlgebraicMassIdentifier, LeastSquaresMassIdentifier
from .motor_servo import MotorServo
from .pendulum_arm import PendulumArm
from .scenario import Scenario
from .sensor import Sensor
from .supervisor import Supervisor
from .trajectory import Trajectory
from .udp_gateway import UdpGateway

__all__ = ["AlgebraicMassIdentifier", "EspritIdentifier", "GravityArm", "LeastSquaresMassIdentifier", "LqgController", "MotorServo",
           "PendulumArm", "Scenario", "Sensor", "Supervisor", "Trajectory", "UdpGateway"]
