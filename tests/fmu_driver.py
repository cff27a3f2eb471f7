"""Drive one FMU through fmpy's FMU2Slave directly, the way tests/c/importer.c does."""

from __future__ import annotations

import contextlib
import math
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

# The session's DCP slave (tests/conftest.py, `flexfmu device sensor --protocol dcp`), which every
# generic test of the DcpGateway FMU drives: it cannot run without its slave's description.
DCP_SLAVE_PORT = 50700
DCP_SLAVE_DESCRIPTION = (
    Path(tempfile.gettempdir()) / "flexfmu-tests" / f"sensor_{DCP_SLAVE_PORT}.dcpx"
)  # dcp_slaves.py's name

# Settings that give each FMU of fmus/ a non-trivial state and output (delay lines, noise,
# interpolated tables). An FMU without an entry runs with its defaults.
INTERESTING = {
    "Sensor": {
        "delay": 0.03,
        "noise_std": 0.1,
        "sample_period": 0.01,
        "quantization": 0.001,
        "seed": 7,
        "true_value": 0.25,
    },
    "Scenario": {"table": "0 0 1; 0.1 1 1; 0.2 -1 2", "interpolation": "linear,hold,hold,hold"},
    "PendulumArm": {"pendulum_locked": False, "release_angle": 0.5},
    "LqgController": {"design_lengths": "0.0621", "design_length": 0.0621},
    "EspritIdentifier": {"window": 36, "block_rows": 6, "update_every": 3},
    # samples every 1/60 s whatever the step: adapts on its 6th detection, after the tests' first 40 steps of 2 ms
    "Supervisor": {"persistence": 6, "tolerance": 10.0},
    # decides 60 samples after the start (free from the start), inside the tests' stepping
    "FilterBankSupervisor": {"decision_time": 1.0},
    # the Butterworth prefilter: scipy.signal, which a portable build bundles as a declared runtime import
    "LeastSquaresMassIdentifier": {"cutoff_frequency": 10.0, "motor_angle": 0.3, "coupling_torque": 2.0},
    # a reference 0.2 rad below where the motor and the link rest: the command moves
    "TipController": {"reference": 1.37},
    # against `flexfmu device sensor` on the default port (started by tests/conftest.py)
    "UdpGateway": {"device_parameters": "delay=0.03;noise_std=0.1;sample_period=0.01;seed=7", "u_1": 0.25},
    # against the session's DCP slave (started by tests/conftest.py), a Sensor with the same settings
    "DcpGateway": {
        "slave_description": str(DCP_SLAVE_DESCRIPTION),
        "input_signals": "true_value",
        "output_signals": "measured_value",
        "slave_parameters": "delay=0.03;noise_std=0.1;sample_period=0.01;seed=7",
        "u_1": 0.25,
    },
}
# Real inputs left at their start values instead of following sin(7 t): a catch held above 0.5 would
# keep the supervisor from ever adapting, and a release rising and falling would restart the filter bank.
UNDRIVEN = {"Supervisor": ("pendulum_lock",), "FilterBankSupervisor": ("pendulum_lock", "pendulum_release")}
# The sample periods of the sampled FMUs, at which the tests step them (every FMU takes any step).
STEP_SIZE = {
    "LqgController": 1 / 60,
    "EspritIdentifier": 1 / 60,
    "FilterBankSupervisor": 1 / 60,
    "TipController": 0.002,
}


@contextlib.contextmanager
def instance(fmu: Path, settings: dict[str, Any] | None = None, logger=None, name: str = "probe") -> Iterator[Any]:
    """An initialized instance with `settings` applied; yields (slave, model description)."""
    md = read_model_description(str(fmu))
    folder = tempfile.TemporaryDirectory(prefix="fmu_driver_")  # removed once the instance is freed
    unzipped = extract(str(fmu), folder.name)
    slave = FMU2Slave(
        guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name
    )
    callbacks = None
    if logger is not None:
        from fmpy import calloc, free
        from fmpy.fmi2 import (
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    slave.instantiate(callbacks=callbacks)
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        variables = {v.name: v for v in md.modelVariables}
        for key, value in (settings or {}).items():
            v = variables[key]
            {
                "Real": slave.setReal,
                "Integer": slave.setInteger,
                "Boolean": slave.setBoolean,
                "String": slave.setString,
            }[v.type]([v.valueReference], [value])
        slave.exitInitializationMode()
        yield slave, md
    finally:
        slave.terminate()
        slave.freeInstance()
        folder.cleanup()


def real_outputs(md: Any) -> list[Any]:
    return [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]


def real_inputs(md: Any) -> list[Any]:
    return [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]


def step_and_read(slave: Any, md: Any, t0: float, step: float, n: int, drive_inputs: bool = True) -> list[list[float]]:
    """n steps from t0; Real inputs (if driven) follow sin(7 t), Integer inputs count the steps and
    Boolean inputs are true; returns the Real outputs after each step."""
    outs = [v.valueReference for v in real_outputs(md)]
    undriven = UNDRIVEN.get(md.coSimulation.modelIdentifier, ())
    ins = [v.valueReference for v in real_inputs(md) if v.name not in undriven]
    ints = [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type == "Integer"]
    bools = [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type == "Boolean"]
    rows = []
    for k in range(n):
        t = t0 + k * step
        if drive_inputs and ints:
            slave.setInteger(ints, [round(t / step)] * len(ints))
        if drive_inputs and bools:
            slave.setBoolean(bools, [True] * len(bools))
        if drive_inputs and ins:
            slave.setReal(ins, [math.sin(7 * t)] * len(ins))
        slave.doStep(t, step)
        rows.append(list(slave.getReal(outs)) if outs else [])
    return rows
