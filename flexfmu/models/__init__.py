"""Plain-Python models of flexfmu's components; each is wrapped by one FMU definition in fmus/.

Each model is imported on first use (`models.Sensor` imports only flexfmu/models/sensor.py), so an
FMU loads only what its own model needs: a Sensor does not pay for scipy, nor a portable Sensor
FMU carry it.
"""

from __future__ import annotations

import importlib
from typing import Any

_MODULES = {
    "AlgebraicMassIdentifier": "mass_identifiers",
    "DcpGateway": "..dcp.gateway",  # beside the protocol it speaks
    "EspritIdentifier": "esprit_identifier",
    "FilterBankSupervisor": "filter_bank_supervisor",
    "GravityArm": "gravity_arm",
    "IncrementalEncoder": "incremental_encoder",
    "LeastSquaresMassIdentifier": "mass_identifiers",
    "LqgController": "lqg_controller",
    "MotorServo": "motor_servo",
    "PendulumArm": "pendulum_arm",
    "Scenario": "scenario",
    "Sensor": "sensor",
    "Supervisor": "supervisor",
    "TipController": "tip_controller",
    "Trajectory": "trajectory",
    "UdpGateway": "..gateway.udp_gateway",  # beside the protocol it speaks
}
__all__ = sorted(_MODULES)


def __getattr__(name: str) -> Any:
    if name in _MODULES:
        module = _MODULES[name]
        return getattr(importlib.import_module(module if module.startswith(".") else f".{module}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
