"""Run in a fresh interpreter by the portable build: import a staged FMU entry module, take its
slave through a short life (initialization, steps, state save and restore, every output read,
an error report), and write every module this loaded, with its file, as JSON.

usage: python -I -m flexfmu.build.probe STAGE ENTRY_MODULE SLAVE_CLASS STEP OUT.json
(-I: no user site directory, no PYTHON* variable; the build's site-packages still count.)
"""
from __future__ import annotations

import importlib
import json
import sys


def main(stage: str, entry: str, class_name: str, step: float, out: str) -> None:
    sys.path.insert(0, stage)
    module = importlib.import_module(entry)
    cls = getattr(module, class_name)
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
    files = {name: getattr(m, "__file__", None) for name, m in list(sys.modules.items()) if name != "__main__"}
    with open(out, "w") as f:
        json.dump(files, f)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4]), sys.argv[5])
