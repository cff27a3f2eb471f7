"""Our FMUs in a plain C host (no Python linked or preloaded) started the ways real tools start it:
an empty environment, an ordinary PATH on which /usr/bin/python3 is another Python (Debian's
3.11 where installed), and a hostile one: a decoy python3 of the same minor version first on PATH
whose standard library refuses to import, PYTHONHOME and PYTHONPATH pointing at it, and the decoy
as the current directory. The FMU's runtime must start the installation the FMU was built with each time."""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from conftest import BLAS_KERNEL, ORDINARY_ENV
from fmpy import extract, read_model_description
from fmu_driver import INTERESTING, STEP_SIZE, instance

from flexfmu.packaging import builder

STEP, STEPS = 0.01, 20


def run_in_c(
    importer: Path,
    fmu: Path,
    settings: dict,
    step: float = STEP,
    env: dict[str, str] | None = None,
    cwd: Path | None = None,
    prefix: list[str] = (),
    steps: int = STEPS,
) -> subprocess.CompletedProcess:
    """Run `fmu` in the C importer (under `prefix`, a command that runs another: see test_portable)."""
    md = read_model_description(str(fmu))
    variables = {v.name: v for v in md.modelVariables}
    outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    args = []
    for name, value in settings.items():
        if name.startswith("@"):  # importer options: @state=K, @thread=1, @pair=1
            args.append(f"{name}={value}")
            continue
        v = variables[name]
        if v.type == "String":
            args.append(f"s{v.valueReference}={value}")
        elif v.type == "Real":
            args.append(f"{v.valueReference}={value!r}")
    with tempfile.TemporaryDirectory(prefix="c_host_") as unzipped:  # a whole system with portable FMUs is 0.5 GB
        extract(str(fmu), unzipped)
        return subprocess.run(
            [
                *prefix,
                str(importer),
                unzipped,
                md.coSimulation.modelIdentifier,
                md.guid,
                repr(step),
                str(steps),
                ",".join(str(v.valueReference) for v in outputs),
                *args,
            ],
            env=dict(BLAS_KERNEL) if env is None else env,
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=120,
        )


def reference(fmu: Path, settings: dict, step: float = STEP) -> list[list[float]]:
    """The same run through fmpy in this Python process."""
    rows = []
    settings = {k: v for k, v in settings.items() if not k.startswith("@")}  # the C importer's own options
    with instance(fmu, settings) as (slave, md):
        outs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
        for k in range(STEPS + 1):
            rows.append([k * step, *slave.getReal(outs)])
            if k < STEPS:
                slave.doStep(k * step, step)
    return rows


def test_decoy_is_a_real_trap(host_environments):
    """The hostile environment does break an interpreter that honours it (so the test below would
    catch a runtime that lets PATH or PYTHONHOME choose the installation)."""
    env, cwd = host_environments["hostile"]
    done = subprocess.run([sys.executable, "-c", "print('ok')"], env=env, cwd=cwd, capture_output=True, text=True)
    assert done.returncode != 0
    assert "ImportError: the decoy standard library was imported" in done.stderr


def test_debian_python_on_the_ordinary_path_is_another_installation():
    """Where /usr/bin/python3 exists (CI installs Debian's python3), the ordinary PATH really offers
    another Python than the one the FMUs were built with."""
    debian = Path("/usr/bin/python3")
    if not debian.exists():
        pytest.skip("no /usr/bin/python3 on this machine: the 'ordinary' host finds no other Python")
    prefix = subprocess.run(
        [str(debian), "-c", "import sys; print(sys.base_prefix)"], capture_output=True, text=True, env=ORDINARY_ENV
    ).stdout.strip()
    assert Path(prefix).resolve() != Path(sys.base_prefix).resolve()


@pytest.mark.parametrize("host", ["bare", "ordinary", "hostile", "worker thread"])
@pytest.mark.parametrize("name", [d.name for d in builder.find_definitions()])
def test_fmu_runs_in_a_c_host_started_as_tools_start_it(c_importer, project_fmus, host_environments, name, host):
    """... and from a host thread other than the one that loaded the FMU, as a C++ master that
    steps on a worker thread does (the runtime keeps one Python thread state for it)."""
    settings = {k: v for k, v in INTERESTING.get(name, {}).items() if isinstance(v, (float, str))}
    step = STEP_SIZE.get(name, STEP)
    env, cwd = host_environments["ordinary" if host == "worker thread" else host]
    if host == "worker thread":
        settings["@thread"] = "1"
    done = run_in_c(c_importer, project_fmus[name], settings, step, env, cwd)
    assert done.returncode == 0, done.stderr
    rows = [[float(x) for x in line.split(",")] for line in done.stdout.split()]
    np.testing.assert_allclose(np.array(rows), np.array(reference(project_fmus[name], settings, step)), atol=1e-12)
    assert len(rows) == STEPS + 1


@pytest.mark.parametrize("name", ["Sensor", "GravityArm"])
def test_two_host_threads_step_two_instances_at_once_as_one_alone(c_importer, project_fmus, host_environments, name):
    """Two instances of one FMU in one C host, each stepped 10,000 times on a thread of its own at
    the same time (the runtime gives each thread a Python thread state): each instance's rows are those
    of the same FMU run alone, to the last digit."""
    settings = {k: v for k, v in INTERESTING.get(name, {}).items() if isinstance(v, (float, str))}
    env, cwd = host_environments["ordinary"]
    step = STEP_SIZE.get(name, STEP)
    alone = run_in_c(c_importer, project_fmus[name], settings, step, env, cwd, steps=10_000)
    pair = run_in_c(c_importer, project_fmus[name], {**settings, "@pair": "1"}, step, env, cwd, steps=10_000)
    assert alone.returncode == 0 and pair.returncode == 0, pair.stderr
    blocks = pair.stdout.split("# instance 1\n")
    assert blocks[0].removeprefix("# instance 0\n") == alone.stdout and blocks[1] == alone.stdout
    assert len(alone.stdout.splitlines()) == 10_001


def test_step_exception_is_logged_in_the_c_host_with_percent_intact(c_importer, test_fmus):
    done = run_in_c(c_importer, test_fmus["Faulty"], {"fail_at": 0.05})
    assert done.returncode == 7  # fmi2DoStep returned Error
    assert (
        "[c_importer][3][logStatusError] c_importer: ValueError in fmi2DoStep at t=0.05 s: "
        "deliberate failure: 100% broken at t=0.05" in done.stderr
    )
