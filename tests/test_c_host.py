"""Our FMUs in a plain C host: no Python linked or preloaded, a bare environment."""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description

from flexfmu.build import builder
from fmu_driver import INTERESTING, STEP_SIZE, instance

STEP, STEPS = 0.01, 20


def run_in_c(importer: Path, fmu: Path, settings: dict, step: float = STEP) -> subprocess.CompletedProcess:
    md = read_model_description(str(fmu))
    variables = {v.name: v for v in md.modelVariables}
    outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    args = []
    for name, value in settings.items():
        v = variables[name]
        if v.type == "String":
            args.append(f"s{v.valueReference}={value}")
        elif v.type == "Real":
            args.append(f"{v.valueReference}={value!r}")
    unzipped = extract(str(fmu))
    return subprocess.run([str(importer), unzipped, md.coSimulation.modelIdentifier, md.guid, repr(step), str(STEPS),
                           ",".join(str(v.valueReference) for v in outputs), *args],
                          env={}, capture_output=True, text=True, timeout=120)


def reference(fmu: Path, settings: dict, step: float = STEP) -> list[list[float]]:
    """The same run through fmpy in this Python process."""
    rows = []
    with instance(fmu, settings) as (slave, md):
        outs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
        for k in range(STEPS + 1):
            rows.append([k * step, *slave.getReal(outs)])
            if k < STEPS:
                slave.doStep(k * step, step)
    return rows


@pytest.mark.parametrize("name", [d.name for d in builder.find_definitions()])
def test_fmu_runs_in_a_c_host_with_a_bare_environment(c_importer, project_fmus, name):
    settings = {k: v for k, v in INTERESTING.get(name, {}).items() if isinstance(v, (float, str))}
    step = STEP_SIZE.get(name, STEP)
    done = run_in_c(c_importer, project_fmus[name], settings, step)
    assert done.returncode == 0, done.stderr
    rows = [[float(x) for x in line.split(",")] for line in done.stdout.split()]
    np.testing.assert_allclose(np.array(rows), np.array(reference(project_fmus[name], settings, step)), atol=1e-12)
    assert len(rows) == STEPS + 1


def test_step_exception_is_logged_in_the_c_host_with_percent_intact(c_importer, test_fmus):
    done = run_in_c(c_importer, test_fmus["Faulty"], {"fail_at": 0.05})
    assert done.returncode == 7  # fmi2DoStep returned Discard
    assert "[c_importer][3][logStatusError] c_importer: ValueError in do_step at t=0.05 s: " \
           "deliberate failure: 100% broken at t=0.05" in done.stderr
