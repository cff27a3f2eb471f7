"""Portable FMUs (flexfmu build --portable) on a machine without Python, as the C importer sees one:
a private mount namespace in which every Python installation is hidden behind an empty directory
(the build interpreter's prefix, the virtual environment, /usr/lib/python3*, /usr/local/lib/python3*),
started with PATH=/usr/bin:/bin."""

from __future__ import annotations

import glob
import io
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from conftest import ORDINARY_ENV, VERSION
from fmu_driver import INTERESTING, STEP_SIZE
from test_c_host import STEP, STEPS, reference, run_in_c

from flexfmu import load_system, run_system
from flexfmu.packaging import builder
from flexfmu.ssp.container_export import export_fmu

PAPER_B = Path(__file__).parent.parent / "systems" / "paper_b" / "experiment1.ssd"
NAMES = [d.name for d in builder.find_definitions()]


@pytest.fixture(scope="session")
def portable_fmus() -> dict[str, Path]:
    return {p.stem: p for p in builder.build_fmus(portable=True)}


def _hidden_pythons() -> list[str]:
    found = {sys.base_prefix, sys.prefix, *glob.glob("/usr/lib/python3*"), *glob.glob("/usr/local/lib/python3*")}
    return sorted(p for p in found if os.path.exists(p))


@pytest.fixture(scope="session")
def without_python(tmp_path_factory) -> list[str]:
    """A command prefix that runs a program with every Python installation hidden."""
    if sys.platform != "linux" or os.geteuid() != 0 or shutil.which("unshare") is None:
        pytest.skip("hiding Python needs Linux, root and unshare (CI runs as root)")
    if subprocess.run(["unshare", "--mount", "true"], capture_output=True).returncode != 0:
        pytest.skip("this machine does not allow a private mount namespace (unshare --mount)")
    root = tmp_path_factory.mktemp("no_python")
    empty = root / "empty"
    empty.mkdir()
    script = root / "hide_python.sh"
    binds = "".join(f'mount --bind "{empty}" "{p}"\n' for p in _hidden_pythons())
    script.write_text(f'#!/bin/sh\nset -e\n{binds}exec "$@"\n')
    script.chmod(0o755)
    return ["unshare", "--mount", "--propagation", "private", str(script)]


def settings_of(name: str) -> dict:
    return {k: v for k, v in INTERESTING.get(name, {}).items() if isinstance(v, (float, str))}


def test_the_namespace_really_hides_python(without_python):
    check = "".join(f'[ -z "$(ls -A {p})" ] || echo "{p} is not empty"; ' for p in _hidden_pythons())
    done = subprocess.run(
        [*without_python, "sh", "-c", check + "python3 -c 1"], env=ORDINARY_ENV, capture_output=True, text=True
    )
    assert done.returncode != 0 and done.stdout.strip() == ""  # every hidden directory is empty
    assert "No module named 'encodings'" in done.stderr or "not found" in done.stderr


@pytest.mark.parametrize("name", NAMES)
def test_portable_fmu_runs_without_python_bit_for_bit(c_importer, project_fmus, portable_fmus, without_python, name):
    step = STEP_SIZE.get(name, STEP)
    done = run_in_c(c_importer, portable_fmus[name], settings_of(name), step, ORDINARY_ENV, prefix=without_python)
    assert done.returncode == 0, done.stderr
    rows = np.array([[float(x) for x in line.split(",")] for line in done.stdout.split()])
    assert rows.shape[0] == STEPS + 1
    np.testing.assert_array_equal(rows, np.array(reference(project_fmus[name], settings_of(name), step)))


def test_normal_fmu_fails_there_with_a_clear_message(c_importer, project_fmus, without_python):
    done = run_in_c(c_importer, project_fmus["Sensor"], {}, STEP, ORDINARY_ENV, prefix=without_python)
    assert done.returncode == 4  # fmi2Instantiate returned NULL: no crash
    assert "[logStatusFatal] flexfmu: cannot load " in done.stderr
    assert "libpython3" in done.stderr and "No such file or directory" in done.stderr


def test_whole_system_of_portable_fmus_runs_without_python(c_importer, tmp_path, project_fmus, without_python):
    """Paper B experiment 1 as one container FMU of portable FMUs: eight FMUs in one C process
    share the interpreter the first one starts; the outputs are the normal container's in fmpy."""
    portable = export_fmu(PAPER_B, tmp_path / "portable.fmu", fmu_for=builder.portable_counterpart)
    normal = export_fmu(PAPER_B, tmp_path / "normal.fmu")
    done = run_in_c(c_importer, portable, {}, 0.002, ORDINARY_ENV, prefix=without_python)
    assert done.returncode == 0, done.stderr
    rows = np.array([[float(x) for x in line.split(",")] for line in done.stdout.split()])
    np.testing.assert_array_equal(rows, np.array(reference(normal, {}, 0.002)))


def test_portable_fmu_holds_no_path_of_the_build_machine(portable_fmus):
    """No path of the build machine (its Python's prefix, the virtual environment, the project) in
    any file of a portable FMU: text files, byte code (compiled with archive-relative names), the
    standard-library zip inside it, the runtime, libpython and every other binary; and every
    RUNPATH is relative to the file ($ORIGIN)."""
    from flexfmu.packaging import runpath

    build_paths = {sys.base_prefix, sys.prefix, str(Path(__file__).resolve().parents[1])}
    pattern = re.compile("|".join(re.escape(p) for p in build_paths).encode())

    def check(where: str, data: bytes) -> None:
        found = pattern.search(data)
        # libpython keeps its configure-time prefix as a string, which the linker shares with the
        # version string ("...versions/3.11.7" ends in "3.11.7"): it cannot be blanked, and is unused
        # since the runtime sets the interpreter's home
        if found is not None:
            assert where.endswith(builder.libpython().name) and found.group().decode() == sys.base_prefix, (
                where,
                found.group(),
            )
        if data[:4] == b"\x7fELF":
            assert all(v.startswith(b"$ORIGIN") for _, v in runpath.runpaths(data)), where

    for name in ("Sensor", "LqgController"):
        with zipfile.ZipFile(portable_fmus[name]) as z:
            for item in z.infolist():
                data = z.read(item)
                check(f"{name}: {item.filename}", data)
                if item.filename.endswith(".zip"):
                    with zipfile.ZipFile(io.BytesIO(data)) as inner:
                        for member in inner.namelist():
                            check(f"{name}: {item.filename}/{member}", inner.read(member))


def test_portable_and_normal_fmus_share_a_python_host(tmp_path, project_fmus, portable_fmus):
    """In a Python host (our master) a portable FMU uses the host's interpreter and packages (the
    same releases): a system mixing portable and normal FMUs gives the normal system's signals."""
    from flexfmu.ssp import ssd_writer as ssd

    def system(sensor: Path, name: str) -> Path:
        return ssd.write(
            tmp_path / f"{name}.ssd",
            [
                ssd.component("command", project_fmus["Scenario"], "0.002", table="0 0; 0.5 1; 1 -1"),
                ssd.component("vision", sensor, "0.002", delay=0.03, noise_std=0.01, seed=4, sample_period=0.01),
            ],
            ["command.signal_1->vision.true_value"],
            stop=1.0,
        )

    normal = run_system(system(project_fmus["Sensor"], "normal"))
    mixed = run_system(system(portable_fmus["Sensor"], "mixed"))
    for signal in normal.signals:
        np.testing.assert_array_equal(normal[signal], mixed[signal], err_msg=signal)
    assert load_system(tmp_path / "mixed.ssd").components["vision"].info.path == portable_fmus["Sensor"]


def test_portable_fmu_bundles_only_what_its_model_imports(portable_fmus):
    def site_packages(name: str) -> set[str]:
        with zipfile.ZipFile(portable_fmus[name]) as z:
            return {n.split("/")[3] for n in z.namelist() if n.startswith("resources/python/site-packages/")}

    assert site_packages("GravityArm") == set()  # pure Python: math and the standard library only
    assert {"numpy", "numpy.libs"} <= site_packages("Sensor") and "scipy" not in site_packages("Sensor")
    assert "scipy" in site_packages("PendulumArm") and "control" not in site_packages("PendulumArm")
    assert "control" in site_packages("LqgController")


@pytest.mark.parametrize("name", ["Sensor", "PendulumArm", "LqgController"])
def test_portable_state_save_serialize_and_restore_replays_the_run(
    c_importer, project_fmus, portable_fmus, without_python, name
):
    """fmi2GetFMUstate after step 10, serialized, then deserialized and set after step 20: steps
    11-20 come out again, bit for bit, as they do with the normal FMU."""
    step = STEP_SIZE.get(name, STEP)
    settings = {**settings_of(name), "@state": 10}
    portable = run_in_c(c_importer, portable_fmus[name], settings, step, ORDINARY_ENV, prefix=without_python)
    normal = run_in_c(c_importer, project_fmus[name], settings, step, ORDINARY_ENV)
    assert portable.returncode == 0 and normal.returncode == 0, portable.stderr + normal.stderr
    rows = np.array([[float(x) for x in line.split(",")] for line in portable.stdout.split()])
    assert rows.shape[0] == STEPS + 1 + (STEPS - 10)
    np.testing.assert_array_equal(rows[STEPS + 1 :], rows[11 : STEPS + 1])
    assert np.ptp(rows[11:, 1:]) > 0  # the replayed part moves
    assert portable.stdout == normal.stdout


def test_portable_fmu_reports_a_model_error_as_the_normal_one(c_importer, test_fmus, tmp_path, without_python):
    portable = builder.build_fmus(out_dir=tmp_path, fmus_dir=Path(__file__).parent / "fmus", portable=True)
    done = run_in_c(c_importer, portable[0], {"fail_at": 0.05}, STEP, ORDINARY_ENV, prefix=without_python)
    normal = run_in_c(c_importer, test_fmus["Faulty"], {"fail_at": 0.05}, STEP, ORDINARY_ENV)
    assert done.returncode == normal.returncode == 7

    def without_key(text: str) -> str:  # the entry module is named after its build's key
        return re.sub(r"_[0-9a-f]{12}\.py:", ".py:", text)

    message = (
        "[c_importer][3][logStatusError] c_importer: ValueError in fmi2DoStep at t=0.05 s: "
        "deliberate failure: 100% broken at t=0.05 (faulty.py:"
    )
    assert message in without_key(done.stderr)
    assert without_key(done.stderr) == without_key(normal.stderr)


# no imports of its own; numpy; numpy, with python-control bundled as a declared run-time import
PORTABLE_FMI3 = ("Sensor", "LqgController", "TipController")


@pytest.fixture(scope="session")
def portable_fmi3_fmus(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("portable_fmi3")
    return {p.stem: p for p in builder.build_fmus(list(PORTABLE_FMI3), out_dir=out, portable=True, fmi=3)}


@pytest.mark.parametrize("name", PORTABLE_FMI3)
def test_a_portable_fmi3_fmu_runs_without_python_as_the_normal_fmi3_build(
    c_importer3, fmi3_fmus, portable_fmi3_fmus, without_python, name
):
    """In the plain C FMI 3.0 importer from a worker thread, its state serialized after step 40 and
    replayed; a sampled one in event mode, its clock ticked every third step."""
    from test_fmi3 import PERIOD, SUBSTEPS, rows_of, run_in_c3

    fmu = portable_fmi3_fmus[name]
    md = fmpy.read_model_description(str(fmu))
    assert md.fmiVersion == "3.0" and f"binaries/x86_64-linux/lib{VERSION}.so.1.0" in zipfile.ZipFile(fmu).namelist()
    clocks = [v.valueReference for v in md.modelVariables if v.type == "Clock"]
    options = {"thread": "1", "state": "40", **({"clock": f"{clocks[0]}:{SUBSTEPS}"} if clocks else {})}
    step = PERIOD[name] / SUBSTEPS if clocks else STEP_SIZE.get(name, STEP)
    settings = {**settings_of(name), **({"reference": 0.1} if name == "LqgController" else {})}  # a step to follow
    hidden = run_in_c3(c_importer3, fmu, settings, step, prefix=without_python, **options)
    assert hidden.returncode == 0, hidden.stderr
    normal = run_in_c3(c_importer3, fmi3_fmus[name], settings, step, **options)
    assert normal.returncode == 0, normal.stderr
    rows = rows_of(hidden.stdout)
    assert rows == rows_of(normal.stdout) and len(rows) > 100 and len({tuple(r[1:]) for r in rows}) > 1
    assert bool(clocks) == (name != "Sensor")
