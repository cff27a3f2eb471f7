"""What the FMI 3.0 runtime (flexfmu/packaging/runtime3.c) calls: one `Instance` per fmi3Instance.

An FMI 3.0 FMU built by `flexfmu build --fmi 3` carries the same entry module and ModelSlave as
the FMI 2.0 one; only its binary and modelDescription.xml differ. The runtime imports the entry
module, and each fmi3InstantiateCoSimulation makes an `Instance` over a new slave. Every FMI call
then comes here with plain Python values (tuples of value references, lists of values), and the
runtime hands the messages of `logs()` to the importer's logger, the worst of their statuses being
the call's status.

The slave keeps pythonfmu's Python declarations (Fmi2Slave, its variables and log queue): the
variables' value references, their types and the model's whole life cycle are the FMI 2.0 FMU's, so
that both builds step the same code. The value reference after the model's variables is `time`,
the independent variable FMI 3.0 requires (flexfmu/packaging/model_description3.py).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from .slave import ModelSlave


class Instance:
    """One FMI 3.0 co-simulation instance of a ModelSlave class."""

    def __init__(self, slave_class: type[ModelSlave], instance_name: str, resources: str, visible: bool) -> None:
        self._args = {"instance_name": instance_name, "resources": resources, "visible": visible}
        self._slave_class = slave_class
        self.slave = slave_class(**self._args)
        self.time_ref = len(self.slave.vars)

    def logs(self) -> list[tuple[int, str, str]]:
        """The slave's messages since the last call, as (status, category, message), now taken."""
        queue = self.slave.log_queue
        taken = [(int(m.status), str(m.category), str(m.msg)) for m in queue]
        queue.clear()
        return taken

    # -- values ------------------------------------------------------------------------------------
    def get_float64(self, vrs: Sequence[int]) -> list[float]:
        if self.time_ref not in vrs:
            return self.slave.get_real(list(vrs))
        return [float(self.slave._time) if vr == self.time_ref else self.slave.get_real([vr])[0] for vr in vrs]

    def get_int32(self, vrs: Sequence[int]) -> list[int]:
        return self.slave.get_integer(list(vrs))

    def get_boolean(self, vrs: Sequence[int]) -> list[bool]:
        return self.slave.get_boolean(list(vrs))

    def get_string(self, vrs: Sequence[int]) -> list[str]:
        return self.slave.get_string(list(vrs))

    def set_float64(self, vrs: Sequence[int], values: list[float]) -> None:
        if self.time_ref in vrs:
            raise ValueError(f"valueReference {self.time_ref} is time, the independent variable: it cannot be set")
        self.slave.set_real(list(vrs), values)

    def set_int32(self, vrs: Sequence[int], values: list[int]) -> None:
        self.slave.set_integer(list(vrs), values)

    def set_boolean(self, vrs: Sequence[int], values: list[bool]) -> None:
        self.slave.set_boolean(list(vrs), values)

    def set_string(self, vrs: Sequence[int], values: list[str]) -> None:
        self.slave.set_string(list(vrs), values)

    # -- life cycle --------------------------------------------------------------------------------
    def enter_initialization_mode(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self.slave.setup_experiment(start_time, stop_time, tolerance)
        self.slave.enter_initialization_mode()

    def exit_initialization_mode(self) -> None:
        self.slave.exit_initialization_mode()

    def do_step(self, current_time: float, step_size: float) -> bool:
        return bool(self.slave.do_step(current_time, step_size))

    def terminate(self) -> None:
        self.slave.terminate()

    def reset(self) -> None:
        """Back to the state just after instantiation: a new slave, as fmi3Reset requires."""
        self.slave = self._slave_class(**self._args)

    # -- state -------------------------------------------------------------------------------------
    def get_state(self) -> bytes:
        return bytes(self.slave._get_fmu_state())

    def set_state(self, state: Any) -> None:
        self.slave._set_fmu_state(bytes(state))
