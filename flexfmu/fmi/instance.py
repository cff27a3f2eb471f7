"""What the FMU's binary (flexfmu/packaging/runtime.h) calls: one `Instance` per FMI instance.

Every FMU that flexfmu builds carries an entry module and a ModelSlave; its binary, FMI 2.0
(runtime2.c) or FMI 3.0 (runtime3.c), imports the entry module, and each instantiation makes an
`Instance` over a new slave (FMI 3.0: the subclass in fmi3.py). The binary calls the slave's own
get, set and step methods directly on the hot path, and the Instance's methods for the rest, with
plain Python values (tuples of value references, lists of values); it hands the messages of `logs()`
to the importer's logger, the worst of their statuses being the call's status.

The slave keeps pythonfmu's Python declarations (Fmi2Slave, its variables and log queue): the
variables' value references, their types and the model's whole life cycle are declared once, and
pythonfmu's packaging writes the FMU's files; pythonfmu's binary is not used.
"""

from __future__ import annotations

from typing import Any

from .slave import ModelSlave


class Instance:
    """One co-simulation instance of a ModelSlave class."""

    time_ref = -1  # the value reference of time: FMI 2.0 has none among the variables

    def __init__(self, slave_class: type[ModelSlave], instance_name: str, resources: str, visible: bool) -> None:
        self._args = {"instance_name": instance_name, "resources": resources, "visible": visible}
        self._slave_class = slave_class
        self.slave = slave_class(**self._args)

    def logs(self) -> list[tuple[int, str, str]]:
        """The slave's messages since the last call, as (status, category, message), now taken."""
        queue = self.slave.log_queue
        taken = [(int(m.status), str(m.category), str(m.msg)) for m in queue]
        queue.clear()
        return taken

    # -- life cycle --------------------------------------------------------------------------------
    def enter_initialization_mode(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self.slave.setup_experiment(start_time, stop_time, tolerance)
        self.slave.enter_initialization_mode()

    def exit_initialization_mode(self) -> None:
        self.slave.exit_initialization_mode()

    def do_step(self, current_time: float, step_size: float) -> bool:
        return bool(self.slave.do_step(current_time, step_size))  # the binary calls the slave's own

    def terminate(self) -> None:
        self.slave.terminate()

    def reset(self) -> None:
        """Back to the state just after instantiation: a new slave, as fmiXReset requires."""
        self.slave = self._slave_class(**self._args)

    def last_successful_time(self) -> float:
        """The time the slave has reached (FMI 2.0's fmi2LastSuccessfulTime)."""
        return float(self.slave._time)

    # -- state -------------------------------------------------------------------------------------
    def get_state(self) -> bytes:
        return bytes(self.slave._get_fmu_state())

    def set_state(self, state: Any) -> None:
        self.slave._set_fmu_state(bytes(state))
