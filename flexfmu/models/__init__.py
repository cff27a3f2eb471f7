"""Plain-Python models of flexfmu's components; each is wrapped by one FMU definition in fmus/."""
from .scenario import Scenario
from .sensor import Sensor

__all__ = ["Scenario", "Sensor"]
