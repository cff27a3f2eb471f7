"""Our exports in other co-simulation tools, run as their users run them: Ecos's command line with
nothing but --stopTime and --stepSize, fmucontainer's command line with its defaults, libcosim's
SSP loader from a Python script. Each must compute the system our master computes with the same
coupling: these tools all couple as `algorithm="jacobi"` does (every output read, then every input
set, then every component stepped)."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import stat
import subprocess
import sys
import time
import zipfile
from fractions import Fraction
from pathlib import Path

import fmpy
import numpy as np
import pytest

from flexfmu import load_system
from flexfmu.master.run import execute
from flexfmu.ssp.export import export_ssp

pytestmark = pytest.mark.integration

PROJECT = Path(__file__).parent.parent
EXPERIMENT1 = PROJECT / "systems" / "paper_b" / "experiment1.ssd"
ADAPTIVE_DROP = PROJECT / "systems" / "paper_a" / "adaptive_drop.ssd"


@pytest.fixture(scope="module")
def exported(tmp_path_factory, project_fmus) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("exports")
    return {
        "experiment1": export_ssp(EXPERIMENT1, out / "experiment1.ssp"),
        "adaptive_drop": export_ssp(ADAPTIVE_DROP, out / "adaptive_drop.ssp"),
    }


def _jacobi(system: Path, stop: float, step: Fraction | None = None):
    """Our master's run of `system` coupled as the other tools couple, every component at `step`
    when one is given (as a tool with one step size runs it)."""
    desc = dataclasses.replace(load_system(system, stop_time=stop), algorithm="jacobi")
    if step is not None:
        desc = dataclasses.replace(
            desc, base_step=step, components={n: dataclasses.replace(s, step=step) for n, s in desc.components.items()}
        )
    return desc, execute(desc)


# -- Ecos (the ecospy package's command line) -------------------------------------------------------------
@pytest.fixture(scope="module")
def ecos(tmp_path_factory) -> Path:
    """The `ecos` executable that the ecospy wheel ships (made executable in a copy if the wheel's
    file is not); it needs Debian's libtbb12, which .ci/run installs."""
    import ecospy

    exe = Path(ecospy.__file__).parent / "binaries" / "ecos"
    if not os.access(exe, os.X_OK):
        copy = tmp_path_factory.mktemp("ecos") / "ecos"
        shutil.copy2(exe, copy)
        copy.chmod(copy.stat().st_mode | stat.S_IXUSR)
        exe = copy
    done = subprocess.run([str(exe), "--version"], capture_output=True, text=True)
    assert done.returncode == 0, f"ecos does not start (is libtbb12 installed?): {done.stderr}"
    return exe


def _ecos_csv(path: Path) -> dict[str, np.ndarray]:
    """Ecos's CSV: a header 'iterations, time, component::variable[TYPE], ...' and one row per
    step, separated by ', ' (string values are written unquoted; ours hold no ', ')."""
    lines = path.read_text().splitlines()
    head = lines[0].split(", ")
    rows = [line.split(", ") for line in lines[1:]]
    assert rows and all(len(r) == len(head) for r in rows), "a row does not split into the header's columns"
    columns = {}
    for i, h in enumerate(head):
        name, _, kind = h.partition("[")
        cells = [r[i] for r in rows]
        if kind.startswith("STR"):
            continue
        if kind.startswith("BOOL"):
            columns[name.replace("::", ".")] = np.array([c in ("1", "true") for c in cells], float)
        else:
            columns[name.replace("::", ".")] = np.array([float(c) for c in cells])
    return columns


def _run_ecos(ecos: Path, ssp: Path, folder: Path, stop: float, step: float) -> dict[str, np.ndarray]:
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy(ssp, folder / ssp.name)
    done = subprocess.run(
        [str(ecos), "simulate", "--path", ssp.name, "--stopTime", repr(stop), "--stepSize", repr(step)],
        cwd=folder,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return _ecos_csv(folder / ssp.with_suffix(".csv").name)


def test_ecos_runs_experiment1_as_our_master(ecos, exported, tmp_path):
    """Paper B experiment 1 in Ecos: the bound values are the FMUs' own start values in the export,
    so Ecos runs the strain-gauge noise, the encoder and the filtered-LS cut-off we bind, and every
    output that is not a direct feedthrough agrees with our Jacobi run to the 6 decimals Ecos writes.
    Ecos writes a feedthrough output (the coupling torque, the sensors, the identifiers) read after
    it has set that step's inputs, our master the value it passed on, so those are compared where
    they settle: the algebraic estimate after it converged."""
    theirs = _run_ecos(ecos, exported["experiment1"], tmp_path, 2.0, 0.002)
    assert theirs["strain_gauge.noise_std"][0] == 0.05 and theirs["filtered_least_squares.cutoff_frequency"][0] == 10.0
    assert theirs["arm.tip_mass"][0] == 1.69
    desc, ours = _jacobi(exported["experiment1"], 2.0)
    rows = np.searchsorted(ours.time, theirs["time"] - 1e-9)
    np.testing.assert_allclose(ours.time[rows], theirs["time"], atol=1e-9)
    compared = 0
    for cname, spec in desc.components.items():
        for output, depends in spec.info.output_dependencies.items():
            name = f"{cname}.{output}"
            if depends == () and name in ours.signals and spec.info.variables[output].type == "Real":
                np.testing.assert_allclose(
                    theirs[name], np.asarray(ours[name])[rows], rtol=0, atol=1.0001e-6, err_msg=name
                )
                compared += 1
    assert compared >= 6  # trajectory, motor (angle, rate, torque), arm (tip angle, rate)
    converged = theirs["algebraic.converged"] > 0
    assert converged[-1] and ours["algebraic.converged"][-1]
    assert theirs["algebraic.mass_estimate"][-1] == pytest.approx(ours["algebraic.mass_estimate"][rows[-1]], abs=1e-6)
    assert ours["algebraic.mass_estimate"][-1] == pytest.approx(1.69, rel=0.02)


@pytest.mark.parametrize("per_second", [60, 300])
def test_ecos_runs_the_adaptive_drop_as_our_master(ecos, exported, tmp_path, per_second):
    """Paper A's adaptive drop in Ecos, every FMU at one step: at 1/60 s, and at 1/300 s, where the
    controller, ESPRIT and the supervisor act at their own 1/60 s sample instants. The pendulum is
    released, detected and identified at the same instant as in our Jacobi run at that step."""
    step = Fraction(1, per_second)
    theirs = _run_ecos(ecos, exported["adaptive_drop"], tmp_path, 5.0, float(step))
    _, ours = _jacobi(exported["adaptive_drop"], 5.0, step)
    assert theirs["scenario.signal_2"][-1] == 1.0  # the release command of the scenario's bound table

    def adapted(t, flags) -> float:
        assert flags.any(), "it should adapt within the run"
        return float(t[np.argmax(flags > 0)])

    theirs_at = adapted(theirs["time"], theirs["supervisor.adapted"])
    ours_at = adapted(ours.time, np.asarray(ours["supervisor.adapted"]))
    assert abs(theirs_at - ours_at) <= 1 / 60 + 1e-9 and 3.9 < ours_at < 4.5
    assert theirs["supervisor.pendulum_length_estimate"][-1] == pytest.approx(
        ours["supervisor.pendulum_length_estimate"][-1], rel=1e-4
    )


# -- fmucontainer's command line -------------------------------------------------------------------------
def _fmucontainer(export: Path, folder: Path, step: float) -> Path:
    """`fmucontainer -container NAME.ssp:STEP` in `folder`, as a user runs it: the container FMU."""
    ssp = folder / export.name
    shutil.copy(export, ssp)
    exe = Path(sys.executable).parent / "fmucontainer"
    done = subprocess.run(
        [str(exe), "-container", f"{ssp.name}:{step!r}"], cwd=folder, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return ssp.with_suffix(".fmu")


def test_fmucontainer_command_line_container_runs_our_bound_values(exported, tmp_path, project_fmus):
    """`fmucontainer -container e1.ssp:0.002` with nothing else: fmucontainer reads no
    ParameterBindings, and its container, run by fmpy with no start values, still runs our bound
    strain-gauge noise and encoder: the signals it links agree with our Jacobi run to 1e-9."""
    container = _fmucontainer(exported["experiment1"], tmp_path, 0.002)
    # fmucontainer names an FMU by its file name; the export's copy of a component's FMU is MODEL_COMPONENT.fmu
    pairs = {
        "motorservo.motor_angle": "motor.motor_angle",
        "gravityarm_arm.coupling_torque": "arm.coupling_torque",
        "sensor_strain_gauge.measured_value": "strain_gauge.measured_value",
        "incrementalencoder_encoder.measured_angle": "encoder.measured_angle",
    }
    theirs = fmpy.simulate_fmu(str(container), stop_time=2.0, output_interval=0.002, output=list(pairs))
    _, ours = _jacobi(exported["experiment1"], 2.0)
    np.testing.assert_allclose(theirs["time"], ours.time, atol=1e-12)
    for their_name, our_name in pairs.items():
        np.testing.assert_allclose(theirs[their_name], ours[our_name], rtol=0, atol=1e-9, err_msg=our_name)
    noise = np.asarray(theirs["sensor_strain_gauge.measured_value"]) - np.asarray(ours["arm.coupling_torque"])
    assert 0.04 < np.std(noise[100:]) < 0.06  # the bound 0.05 N.m noise, not the FMU's default of none


# -- libcosim (libcosimpy) -------------------------------------------------------------------------------
LIBCOSIM = """
import json, sys
from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
log_output_level(CosimLogLevel.ERROR)
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
execution = CosimExecution.from_ssp_file(ssp_path=sys.argv[1], step_size=2_000_000)
observer = CosimObserver.create_last_value()
execution.add_observer(observer)
execution.simulate_until(target_time=2_000_000_000)
last = {}
for slave in execution.slave_infos():
    for v in execution.slave_variables(slave.index):
        if v.type == 0:  # Real
            last[f"{slave.name.decode()}.{v.name.decode()}"] = observer.last_real_values(slave.index, [v.reference])[0]
print(json.dumps(last))
"""


def test_libcosim_runs_experiment1_and_its_process_exits(exported, tmp_path):
    """libcosim steps its slaves on worker threads; a Python host whose main thread never imported
    `threading` used to hang at exit, waiting for a worker's kept thread state (flexfmu/packaging/
    python_host.h). The script ends by itself within seconds, with our Jacobi run's final values."""
    folder = tmp_path / "experiment1"
    with zipfile.ZipFile(exported["experiment1"]) as z:
        z.extractall(folder)
    started = time.monotonic()
    done = subprocess.run([sys.executable, "-c", LIBCOSIM, str(folder)], capture_output=True, text=True, timeout=120)
    took = time.monotonic() - started
    assert done.returncode == 0, done.stderr[-3000:]
    last = json.loads(done.stdout.splitlines()[-1])
    _, ours = _jacobi(exported["experiment1"], 2.0)
    assert last["strain_gauge.noise_std"] == 0.05 and last["arm.tip_mass"] == 1.69
    for name in (
        "motor.motor_angle",
        "arm.tip_angle",
        "arm.coupling_torque",
        "algebraic.mass_estimate",
        "filtered_least_squares.mass_estimate",
    ):
        assert last[name] == pytest.approx(ours[name][-1], rel=1e-9, abs=1e-12), name
    assert took < 60, f"the libcosim script took {took:.1f} s"


def test_a_copys_start_values_and_guid_are_its_own(project_fmus, tmp_path):
    from fmpy import read_model_description

    from flexfmu.ssp import start_values

    copy = start_values.write_copy(
        project_fmus["Sensor"],
        {"noise_std": 0.05, "seed": 7, "sample_period": 1 / 60},
        tmp_path / "Sensor_strain_gauge.fmu",
    )
    original, ours = (read_model_description(str(f)) for f in (project_fmus["Sensor"], copy))
    starts = {v.name: v.start for v in ours.modelVariables}
    assert (starts["noise_std"], starts["seed"], starts["sample_period"]) == ("0.05", "7", "0.016666666666666666")
    assert ours.guid != original.guid
    again = start_values.write_copy(
        project_fmus["Sensor"], {"noise_std": 0.05, "seed": 7, "sample_period": 1 / 60}, tmp_path / "again.fmu"
    )
    assert read_model_description(str(again)).guid == ours.guid  # derived, not random
    result = fmpy.simulate_fmu(str(copy), stop_time=1.0, output_interval=1 / 60, start_values={"true_value": 1.0})
    assert 0.03 < np.std(result["measured_value"]) < 0.07  # it starts from the copy's noise, not from none


def test_fmucontainer_command_line_container_runs_the_adaptive_drop(exported, tmp_path, project_fmus):
    """Paper A's adaptive drop through fmucontainer's command line at 1/60 s, run by fmpy with its
    defaults: the supervisor's length, which the container links to the controller, is scheduled at
    our Jacobi run's instant and value."""
    container = _fmucontainer(exported["adaptive_drop"], tmp_path, 1 / 60)
    theirs = fmpy.simulate_fmu(
        str(container), stop_time=5.0, output_interval=1 / 60, output=["supervisor.pendulum_length_estimate"]
    )
    _, ours = _jacobi(exported["adaptive_drop"], 5.0, Fraction(1, 60))
    length = np.asarray(theirs["supervisor.pendulum_length_estimate"])
    ours_length = np.asarray(ours["supervisor.pendulum_length_estimate"])
    assert length[-1] > 0, "the container's pendulum is released and identified"
    assert theirs["time"][np.argmax(length > 0)] == pytest.approx(ours.time[np.argmax(ours_length > 0)], abs=1e-9)
    assert length[-1] == pytest.approx(ours_length[-1], rel=1e-9)
