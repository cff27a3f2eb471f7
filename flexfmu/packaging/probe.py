"""Run in a fresh interpreter by every build: import a staged FMU entry module, take its slave
through a short life (initialization, steps, state save and restore, every output read, an error
report) on the model's defaults, then
  - store every value the model's precomputed functions returned (flexfmu/precompute.py) in the
    staged package, so that the FMU reads them at start-up instead of computing them, and
  - write every module this loaded, with its file, as JSON (what a portable FMU must bundle).

usage: python -I probe.py STAGE PACKAGE ENTRY_MODULE SLAVE_CLASS STEP OUT.json
(-I: no user site directory, no PYTHON* variable; the build's site-packages still count.)
"""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
import tempfile


class ProbeError(Exception):
    """The staged FMU could not be imported; the message holds its error output."""


def run(stage: str, package: str, entry: str, class_name: str, step: float) -> dict[str, str | None]:
    """Probe the staged FMU (its library staged as `package`) in a fresh interpreter: module name ->
    file of every module it loaded."""
    with tempfile.TemporaryDirectory(prefix="flexfmu_probe_") as tmp:
        out = os.path.join(tmp, "modules.json")
        done = subprocess.run(
            [sys.executable, "-I", os.path.abspath(__file__), str(stage), package, entry, class_name, repr(step), out],
            capture_output=True,
            text=True,
            timeout=600,
            cwd=tmp,
        )
        if done.returncode != 0:
            raise ProbeError(f"importing the FMU to run it on its defaults failed:\n{done.stderr[-3000:]}")
        with open(out) as f:
            return json.load(f)


def main(stage: str, package: str, entry: str, class_name: str, step: float, out: str) -> None:
    sys.path.insert(0, stage)
    sys.dont_write_bytecode = True  # the build compiles what the FMU carries
    module = importlib.import_module(entry)
    cls = getattr(module, class_name)
    precompute = importlib.import_module(f"{package}.precompute")
    precompute.start_recording()
    for name in cls.model_class.runtime_imports:
        importlib.import_module(name)
    slave = cls(instance_name="probe", resources=stage, visible=False)
    try:
        slave.setup_experiment(0.0)
        slave.enter_initialization_mode()
        slave.exit_initialization_mode()
        for k in range(3):
            slave.do_step(k * step, step)
        slave._set_fmu_state(slave._get_fmu_state())
        for v in slave.vars.values():
            v.getter()
    except Exception:  # a model that cannot run on its defaults here (a gateway with no device)
        pass
    try:
        raise RuntimeError("probe")
    except RuntimeError as e:
        slave._report(e, "do_step", 0.0)  # the error path's modules
    for case in cls.model_class.precompute_cases:
        model = cls.model_class()
        for name, value in case.items():
            setattr(model, name, value)
        model.initialize(0.0)
    precompute.write_recorded(os.path.join(stage, package, precompute.PRECOMPUTED_FILE))
    files = {name: getattr(m, "__file__", None) for name, m in list(sys.modules.items()) if name != "__main__"}
    with open(out, "w") as f:
        json.dump(files, f)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], float(sys.argv[5]), sys.argv[6])
