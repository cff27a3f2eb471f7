"""Bad inputs and faults, tried from outside as a careless or hostile user would (issue 18): each
gives a clear error with its exit code, loses nothing recorded, never hangs, leaves nothing behind."""

from __future__ import annotations

import contextlib
import csv
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

PROJECT = Path(__file__).resolve().parent.parent
EXPERIMENT1 = PROJECT / "systems" / "paper_b" / "experiment1.ssd"


def flexfmu(*args: str, tmp: Path, **kwargs) -> subprocess.Popen:
    """`python -m flexfmu ARGS` with its temporary folders in `tmp` (to see what it leaves)."""
    env = {**os.environ, "TMPDIR": str(tmp)}
    return subprocess.Popen(
        [sys.executable, "-m", "flexfmu", *args],
        cwd=PROJECT,
        env=env,
        text=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        **kwargs,
    )


def wait_for(condition, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError("timed out waiting")
        time.sleep(0.05)


def finished_runs(out: Path) -> int:
    """The runs a sweep into `out` has finished so far, by its index (0 before it has one)."""
    if not (out / "index.csv").exists():
        return 0
    with open(out / "index.csv", newline="") as f:
        return sum(r["status"] == "ok" for r in csv.DictReader(f))


def lines(path: Path) -> list[str]:
    return path.read_text().splitlines() if path.exists() else []


# -- interrupted runs ------------------------------------------------------------------------------


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_a_signal_stops_the_run_at_a_tick_with_every_row_and_a_marker(tmp_path, project_fmus, signum, code):
    out, scratch = tmp_path / "rows.csv", tmp_path / "tmp"
    scratch.mkdir()
    proc = flexfmu("run", str(EXPERIMENT1), "--stop-time", "600", "--output", str(out), tmp=scratch)
    wait_for(lambda: len(lines(out)) > 200)  # flushed every simulated second: the run is stepping
    proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == code, stderr
    assert "Traceback" not in stderr
    name = signal.Signals(signum).name
    assert f"interrupted by {name} at t=" in stderr and str(out) in stderr
    rows = lines(out)
    assert rows[-1].startswith("# INTERRUPTED at t=") and rows[-1].endswith(f"by {name}")
    width = len(rows[0].split(","))
    data = [r.split(",") for r in rows[1:-1]]
    assert len(data) > 200 and all(len(r) == width for r in data)  # whole rows only
    stopped_at = float(rows[-1].split("t=")[1].split()[0])
    assert float(data[-1][0]) == pytest.approx(stopped_at - 0.002, abs=1e-9)  # up to the tick it stopped at
    assert list(scratch.iterdir()) == []  # the FMU extraction folder was removed


def test_a_run_killed_outright_keeps_the_rows_of_all_but_its_last_half_second(tmp_path, project_fmus):
    """SIGKILL (no handler runs): the CSV holds every whole row computed up to CsvObserver.WALL_FLUSH
    (0.5 s) of wall time before the kill, and what follows the last newline, if anything, is a row
    cut short that a reader tells apart. Paced at half real time, a simulated second spans 2 s."""
    out, scratch = tmp_path / "rows.csv", tmp_path / "tmp"
    scratch.mkdir()
    proc = flexfmu("run", str(EXPERIMENT1), "--stop-time", "60", "--realtime", "0.5", "--output", str(out), tmp=scratch)
    wait_for(lambda: len(lines(out)) > 1, timeout=120)  # the row of t = 0, written at once
    first = time.monotonic()
    time.sleep(4.0)
    killed = time.monotonic()
    proc.kill()
    proc.communicate(timeout=60)
    text = out.read_text()
    *rows, tail = text.split("\n")
    width = len(rows[0].split(","))
    assert all(len(r.split(",")) == width for r in rows) and len(tail.split(",")) <= width
    computed = 0.5 * (killed - first)  # s simulated by the kill, at the pace of half real time
    # lost: the rows of at most WALL_FLUSH (0.25 s simulated here), with 0.35 s more for a pace that lags
    # on a busy machine; flushing every simulated second alone would lose up to 1 s of them
    assert float(rows[-1].split(",")[0]) >= computed - 0.6


def test_a_second_signal_stops_at_once_and_still_leaves_whole_rows(tmp_path, project_fmus):
    out, scratch = tmp_path / "rows.csv", tmp_path / "tmp"
    scratch.mkdir()
    proc = flexfmu("run", str(EXPERIMENT1), "--stop-time", "600", "--output", str(out), tmp=scratch)
    wait_for(lambda: len(lines(out)) > 200)
    proc.send_signal(signal.SIGTERM)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 143 and "Traceback" not in stderr, stderr
    rows = lines(out)
    width = len(rows[0].split(","))
    assert rows[-1].startswith("# INTERRUPTED") and all(len(r.split(",")) == width for r in rows[1:-1])


def test_an_interrupted_sweep_keeps_its_finished_runs_and_leaves_no_folders(tmp_path, project_fmus):
    out, scratch = tmp_path / "sweep", tmp_path / "tmp"
    scratch.mkdir()
    proc = flexfmu(
        "sweep",
        str(EXPERIMENT1),
        "--grid",
        "arm.tip_mass=1.15,1.69,2.93",
        "--seeds",
        "6",
        "--stop-time",
        "4",
        "--workers",
        "2",
        "--out",
        str(out),
        tmp=scratch,
    )

    wait_for(lambda: finished_runs(out) >= 1, timeout=120)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in stderr, stderr
    assert "interrupted by SIGINT" in stderr and "index.csv" in stderr
    with open(out / "index.csv", newline="") as f:
        index = list(csv.DictReader(f))
    ok = [r for r in index if r["status"] == "ok"]
    assert len(index) == 18 and 1 <= len(ok) < 18
    assert all((out / "runs" / f"{r['run']}.npz").is_file() for r in ok)
    assert {r["status"] for r in index} <= {"ok", "pending"}
    wait_for(lambda: list(scratch.iterdir()) == [], timeout=10)  # workers' extraction folders too


def test_a_sweep_killed_with_sigkill_leaves_no_traceback_and_resumes(tmp_path, project_fmus):
    """The main process killed, not signalled: its workers leave with it (no BrokenPipeError from a
    worker finishing its run for a parent that is gone), and the sweep run again reuses what
    finished and completes."""
    out, scratch = tmp_path / "sweep", tmp_path / "tmp"
    scratch.mkdir()
    args = ["sweep", str(EXPERIMENT1), "--grid", "arm.tip_mass=1.15,1.69,2.93", "--seeds", "4", "--stop-time", "3"]
    proc = flexfmu(*args, "--workers", "2", "--out", str(out), tmp=scratch)

    wait_for(lambda: finished_runs(out) >= 1, timeout=120)
    proc.kill()
    _, stderr = proc.communicate(timeout=120)  # the pipe closes once every worker has gone too
    assert proc.returncode == -signal.SIGKILL and "Traceback" not in stderr and "leaked" not in stderr, stderr
    wait_for(lambda: list(scratch.iterdir()) == [], timeout=10)  # the workers removed their folders
    done = finished_runs(out)
    again = flexfmu(*args, "--workers", "2", "--out", str(out), tmp=scratch)
    stdout, stderr = again.communicate(timeout=300)
    assert again.returncode == 0 and f"12 runs ({done} already done" in stdout, stderr


DEMO = PROJECT / "systems" / "demo" / "sensor_chain.ssd"


def descendants(pid: int) -> set[int]:
    """Every process below `pid` (Linux: /proc/PID/task/TID/children of each of its threads)."""
    found, todo = set(), [pid]
    while todo:
        for children in Path(f"/proc/{todo.pop()}/task").glob("*/children"):
            with contextlib.suppress(OSError):
                new = {int(c) for c in children.read_text().split()} - found
                found |= new
                todo.extend(new)
    return found


def alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def a_recycling_sweep(out: Path, scratch: Path, seeds: int) -> subprocess.Popen:
    """The demo over `seeds` runs on 2 workers, each replaced after 2 runs (so a long sweep's
    worker replacement happens many times in a few seconds)."""
    args = ["sweep", str(DEMO), "--seeds", str(seeds), "--stop-time", "0.2", "--workers", "2", "--recycle", "2"]
    return flexfmu(*args, "--out", str(out), tmp=scratch)


def test_a_sweep_that_replaces_its_workers_many_times_returns_by_itself(tmp_path, project_fmus):
    """Replacement workers are started by the pool's own thread: a worker's tie to the sweep's
    process must not be to that thread (it ends when the pool closes, and took the workers with it
    while they held the pool's queue lock: the sweep never returned)."""
    out, scratch = tmp_path / "sweep", tmp_path / "tmp"
    scratch.mkdir()
    proc = a_recycling_sweep(out, scratch, 40)
    try:
        stdout, stderr = proc.communicate(timeout=180)
    finally:
        proc.kill()
    assert proc.returncode == 0, stderr
    assert "40 runs (0 already done, 40 run, 0 failed)" in stdout
    assert finished_runs(out) == 40 and len(list((out / "runs").glob("*.npz"))) == 40
    wait_for(lambda: list(scratch.iterdir()) == [], timeout=10)


@pytest.mark.parametrize("when", ["mid-sweep", "after the last run"])
def test_sigterm_ends_a_recycling_sweep_keeping_every_finished_run(tmp_path, project_fmus, when):
    out, scratch = tmp_path / "sweep", tmp_path / "tmp"
    scratch.mkdir()
    total = 30
    proc = a_recycling_sweep(out, scratch, total)
    try:
        wait_for(lambda: finished_runs(out) >= (5 if when == "mid-sweep" else total), timeout=180)
        with contextlib.suppress(ProcessLookupError):
            proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode in ((143,) if when == "mid-sweep" else (0, 143)), stderr
    assert "Traceback" not in stderr, stderr
    with open(out / "index.csv", newline="") as f:
        ok = [r["run"] for r in csv.DictReader(f) if r["status"] == "ok"]
    assert len(ok) >= 5 and all((out / "runs" / f"{run}.npz").is_file() for run in ok)
    wait_for(lambda: list(scratch.iterdir()) == [], timeout=10)


def test_a_sweep_killed_with_sigkill_leaves_no_worker_behind(tmp_path, project_fmus):
    """Killed after its workers were replaced a few times: every process it had started ends too."""
    out, scratch = tmp_path / "sweep", tmp_path / "tmp"
    scratch.mkdir()
    proc = a_recycling_sweep(out, scratch, 200)
    try:
        wait_for(lambda: finished_runs(out) >= 8, timeout=180)
        below = descendants(proc.pid)
        proc.kill()
        proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert below, "the sweep had no worker processes"
    wait_for(lambda: not any(alive(pid) for pid in below), timeout=30)
    assert finished_runs(out) >= 8


def test_a_finished_sweep_leaves_no_extraction_folders(tmp_path, project_fmus):
    out, scratch = tmp_path / "sweep", tmp_path / "tmp"
    scratch.mkdir()
    proc = flexfmu(
        "sweep",
        str(EXPERIMENT1),
        "--grid",
        "arm.tip_mass=1.15,2.93",
        "--stop-time",
        "0.2",
        "--workers",
        "2",
        "--out",
        str(out),
        tmp=scratch,
    )
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    assert list(scratch.iterdir()) == []


# -- bad outputs and files: exit 2 with the path and the fix, before anything runs --------------------


def _cases(tmp: Path) -> dict[str, tuple[list[str], str]]:
    system = str(EXPERIMENT1)
    not_an_fmu = tmp / "notes.fmu"
    not_an_fmu.write_text("hello")
    a_file = tmp / "a_file"
    a_file.write_text("")
    return {
        "--output a directory": (["run", system, "--output", str(tmp)], "--output: is a directory"),
        "--output a device": (
            ["run", system, "--output", "/dev/full"],
            "/dev/full: --output: is not a regular file (a FIFO, a device or a socket)",
        ),
        "--output the system file": (["run", system, "--output", system], "writing would destroy it"),
        "--output = --plot": (
            ["run", system, "--output", str(tmp / "x.png"), "--plot", str(tmp / "x.png")],
            "is also given as --output: one would overwrite the other",
        ),
        "--plot no image": (["run", system, "--plot", str(tmp / "x.cvs")], ".cvs is no image format"),
        "--stop-time inf": (["run", system, "--stop-time", "inf"], "a run needs finite times"),
        "--seed -1": (["run", system, "--seed", "-1"], "--seed: -1 is not a seed. Fix: give an integer of 0 or more"),
        "--settle unknown": (["run", system, "--settle", "arm.nope=1"], "'arm.nope' is not recorded"),
        "info on a non-FMU": (["info", str(not_an_fmu)], "is not an FMI 2.0 or 3.0 co-simulation FMU"),
        "info on a directory": (["info", str(tmp)], "file: is a directory"),
        "info on nothing": (["info", str(tmp / "none.fmu")], "none.fmu: file: no such file"),
        "validate a directory": (["validate", str(tmp)], "file: is a directory"),
        "sweep --out a file": (["sweep", system, "--out", str(a_file)], "--out: is a file, not a folder"),
        "sweep --seeds 0": (["sweep", system, "--out", str(tmp / "s"), "--seeds", "0"], "give --seeds 1 or more"),
        "sweep --metric unknown": (
            ["sweep", system, "--out", str(tmp / "s"), "--metric", "final:arm.nope"],
            "--metric final:arm.nope: 'arm.nope' is not recorded",
        ),
        "export to a directory": (["export", system, "--ssp", str(tmp)], "--ssp: is a directory"),
        "report --out a file": (["report", "paper-b", "--out", str(a_file)], "--out: is a file, not a folder"),
    }


CASE_NAMES = [
    "--output a directory",
    "--output a device",
    "--output the system file",
    "--output = --plot",
    "--plot no image",
    "--stop-time inf",
    "--seed -1",
    "--settle unknown",
    "info on a non-FMU",
    "info on a directory",
    "info on nothing",
    "validate a directory",
    "sweep --out a file",
    "sweep --seeds 0",
    "sweep --metric unknown",
    "export to a directory",
    "report --out a file",
]


@pytest.mark.parametrize("case", CASE_NAMES)
def test_a_bad_output_or_file_is_exit_2_with_the_path_and_the_fix(tmp_path, project_fmus, case, capsys, monkeypatch):
    from flexfmu.cli import main
    from flexfmu.master import component

    instantiated = []
    monkeypatch.setattr(component.Component, "instantiate", lambda self, *a: instantiated.append(self.name))
    args, expected = _cases(tmp_path)[case]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert expected in err and "Fix:" in err, err
    assert instantiated == []
    assert not (tmp_path / "s" / "runs").exists()


def test_a_worker_count_below_one_is_refused(capsys):
    from flexfmu.cli import main

    with pytest.raises(SystemExit) as info:
        main(["sweep", str(EXPERIMENT1), "--grid", "arm.tip_mass=1", "--workers", "0", "--out", "/nonexistent"])
    assert info.value.code == 2 and "--workers: '0': give a whole number of 1 or more" in capsys.readouterr().err


def test_device_port_out_of_range_or_taken(capsys):
    import socket

    from flexfmu.cli import main

    with pytest.raises(SystemExit) as info:
        main(["device", "sensor", "--port", "70000"])
    assert info.value.code == 2 and "'70000' is not a UDP port" in capsys.readouterr().err
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        assert main(["device", "sensor", "--port", str(port)]) == 2
    assert "cannot listen there: Address already in use" in capsys.readouterr().err


def test_a_reader_that_leaves_is_no_traceback(project_fmus):
    proc = subprocess.Popen(
        [sys.executable, "-m", "flexfmu", "info", str(project_fmus["PendulumArm"])],
        cwd=PROJECT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    proc.stdout.close()  # as `| head -0` does
    err = proc.stderr.read()
    assert proc.wait(timeout=60) == 141 and err == ""


def test_a_disk_that_fills_mid_run_keeps_whole_rows_and_a_failed_line(tmp_path, project_fmus):
    """On a 512 kB tmpfs (in a private mount namespace), experiment 1 fills it within a few seconds."""
    if subprocess.run(["unshare", "--mount", "true"], capture_output=True).returncode != 0:
        pytest.skip("unshare --mount is not permitted here")
    out = tmp_path / "kept.csv"
    script = (
        f"mkdir -p {tmp_path}/small && mount -t tmpfs -o size=512k tmpfs {tmp_path}/small && "
        f"{sys.executable} -m flexfmu run {EXPERIMENT1} --stop-time 20 --output {tmp_path}/small/rows.csv; "
        f"code=$?; cp {tmp_path}/small/rows.csv {out}; exit $code"
    )
    done = subprocess.run(["unshare", "--mount", "sh", "-c", script], cwd=PROJECT, capture_output=True, text=True)
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stderr and "writing" in done.stderr and "No space left on device" in done.stderr
    rows = lines(out)
    width = len(rows[0].split(","))
    assert rows[-1].startswith("# FAILED at t=") and "No space left on device" in rows[-1]
    assert len(rows) > 10 and all(len(r.split(",")) == width for r in rows[1:-1])  # whole rows only


def test_an_fmu_without_a_binary_for_this_platform_is_named(tmp_path, project_fmus):
    import zipfile

    from flexfmu import load_system
    from flexfmu.importer.errors import InputError
    from flexfmu.ssp import ssd_writer as ssd

    windows_only = tmp_path / "Sensor.fmu"
    with zipfile.ZipFile(project_fmus["Sensor"]) as a, zipfile.ZipFile(windows_only, "w") as b:
        for item in a.infolist():
            if not item.filename.startswith("binaries/linux64/"):
                b.writestr(item, a.read(item))
    path = ssd.write(tmp_path / "s.ssd", [ssd.component("sensor", windows_only, "0.01")])
    with pytest.raises(InputError, match=r"Sensor.fmu has no binary for this platform \(linux64\): it has none"):
        load_system(path)


def test_our_fmus_ship_only_the_binaries_that_are_tested(project_fmus):
    """pythonfmu packs its stock win64 binary (not our runtime); only the
    linux64 binaries run in the tests, so only they ship."""
    import zipfile

    for name, fmu in project_fmus.items():
        with zipfile.ZipFile(fmu) as z:
            platforms = {n.split("/")[1] for n in z.namelist() if n.startswith("binaries/") and n.count("/") > 1}
        assert platforms == {"linux64"}, name


def test_an_ssp_archive_is_bounded_and_its_extraction_removed(tmp_path, project_fmus, monkeypatch):
    from flexfmu import load_system
    from flexfmu.importer.errors import InputError
    from flexfmu.ssp import reading as ssp
    from flexfmu.ssp.export import export_ssp

    archive = export_ssp(PROJECT / "systems" / "demo" / "sensor_chain.ssd", tmp_path / "demo.ssp")
    monkeypatch.setattr(ssp, "SSP_MAX_BYTES", 1000)
    with pytest.raises(InputError, match="more than the 20000 entries or 0 GiB flexfmu extracts"):
        load_system(archive)
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    proc = flexfmu("validate", str(archive), tmp=scratch)
    assert proc.wait(timeout=120) == 0, proc.stderr.read()
    assert list(scratch.iterdir()) == []


# -- results that were silently wrong ------------------------------------------------------------------


def test_the_run_ends_exactly_at_its_stop_time(tmp_path, project_fmus):
    from flexfmu import run_system

    r = run_system(EXPERIMENT1, stop_time=3.001, outputs=["arm.tip_angle"])
    assert r.time[-1] == 3.001 and r.time[-2] == pytest.approx(3.0)


def test_a_long_step_is_shortened_to_the_stop_time(tmp_path, project_fmus):
    from flexfmu import run_system
    from flexfmu.ssp import ssd_writer as ssd

    path = ssd.write(
        tmp_path / "s.ssd",
        [ssd.component("ramp", project_fmus["Scenario"], "5", table="0 0; 10 10", interpolation="linear")],
        stop=3.0,
    )
    r = run_system(path)
    assert list(r.time) == [0.0, 3.0] and r["ramp.signal_1"][-1] == pytest.approx(3.0)


def test_a_stop_time_off_a_fixed_step_fmus_grid_is_refused(tmp_path, project_fmus):
    """Our sampled FMUs take any step (the controller's last, shortened step holds its output); an
    FMU that declares canHandleVariableCommunicationStepSize false cannot end off its grid."""
    import zipfile

    from flexfmu import load_system, run_system
    from flexfmu.importer.errors import InputError
    from flexfmu.ssp import ssd_writer as ssd

    r = run_system(
        PROJECT / "systems" / "paper_a" / "adaptive_drop.ssd", stop_time=0.101, outputs=["controller.hub_torque"]
    )
    assert r.time[-1] == 0.101 and r["controller.hub_torque"][-1] == r["controller.hub_torque"][-2]
    fixed = tmp_path / "Scenario.fmu"
    with zipfile.ZipFile(project_fmus["Scenario"]) as a, zipfile.ZipFile(fixed, "w") as b:
        for item in a.infolist():
            data = a.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(
                    b'canHandleVariableCommunicationStepSize="true"', b'canHandleVariableCommunicationStepSize="false"'
                )
            b.writestr(item, data)
    path = ssd.write(tmp_path / "s.ssd", [ssd.component("command", fixed, "1/60")], stop=1.0)
    with pytest.raises(InputError) as info:
        load_system(path, stop_time=3.001)
    text = str(info.value)
    assert "Component 'command'" in text and "canHandleVariableCommunicationStepSize=false" in text
    assert "such as 3 or 3.01666667 s" in text


def test_an_unrelated_parameter_file_does_not_redo_a_sweep(tmp_path, project_fmus):
    import shutil

    from flexfmu import sweep

    folder = tmp_path / "paper_b"
    shutil.copytree(PROJECT / "systems" / "paper_b", folder)
    system = folder / "experiment1.ssd"
    text = system.read_text().replace('source="../../build/', f'source="{PROJECT}/build/')
    system.write_text(text)
    first = sweep(system, {"arm.tip_mass": [1.15]}, 1, out=tmp_path / "out", stop_time=0.1, workers=1, progress=False)
    (folder / "unrelated.ssv").write_text((folder / "encoder.ssv").read_text())
    again = sweep(system, {"arm.tip_mass": [1.15]}, 1, out=tmp_path / "out", stop_time=0.1, workers=1, progress=False)
    assert (first.ran, again.ran, again.skipped) == (1, 0, 1)
    (folder / "encoder.ssv").write_text((folder / "encoder.ssv").read_text().replace('value="1024"', 'value="1000"'))
    changed = sweep(system, {"arm.tip_mass": [1.15]}, 1, out=tmp_path / "out", stop_time=0.1, workers=1, progress=False)
    assert changed.ran == 1  # a file the system reads does count


def test_a_truncated_run_file_is_run_again(tmp_path, project_fmus):
    from flexfmu import sweep

    out = tmp_path / "out"
    first = sweep(EXPERIMENT1, {"arm.tip_mass": [1.15, 2.93]}, 1, out=out, stop_time=0.1, workers=1, progress=False)
    victim = out / "runs" / f"{first.rows[0]['run']}.npz"
    victim.write_bytes(victim.read_bytes()[:200])  # as a write cut short leaves it
    again = sweep(EXPERIMENT1, {"arm.tip_mass": [1.15, 2.93]}, 1, out=out, stop_time=0.1, workers=1, progress=False)
    assert (again.ran, again.skipped) == (1, 1)
    import numpy as np

    with np.load(victim) as data:
        assert len(data["time"]) == 51


def test_another_grid_into_the_same_folder_keeps_the_earlier_rows(tmp_path, project_fmus):
    from flexfmu import sweep
    from flexfmu.sweeps import read_index

    out = tmp_path / "out"
    sweep(EXPERIMENT1, {"arm.tip_mass": [1.15]}, 1, out=out, stop_time=0.1, workers=1, progress=False)
    sweep(EXPERIMENT1, {"strain_gauge.noise_std": [0.01]}, 1, out=out, stop_time=0.1, workers=1, progress=False)
    index = read_index(out)
    assert len(index) == 2 and {r["status"] for r in index} == {"ok"}
    assert [r["arm.tip_mass"] for r in index] == ["", "1.15"] and [r["strain_gauge.noise_std"] for r in index] == [
        "0.01",
        "",
    ]


def test_two_sweeps_into_one_folder_do_not_race(tmp_path, project_fmus):
    from flexfmu import sweep
    from flexfmu.importer.errors import InputError

    out = tmp_path / "out"
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    proc = flexfmu(
        "sweep",
        str(EXPERIMENT1),
        "--grid",
        "arm.tip_mass=1.15,1.69,2.93",
        "--seeds",
        "4",
        "--stop-time",
        "2",
        "--workers",
        "1",
        "--out",
        str(out),
        tmp=scratch,
    )
    try:
        wait_for(lambda: (out / "index.csv").exists())
        with pytest.raises(InputError, match="another sweep is writing into this folder"):
            sweep(EXPERIMENT1, {"arm.tip_mass": [1.15]}, 1, out=out, stop_time=0.1, workers=1, progress=False)
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=60)


def test_components_whose_steps_share_no_useful_step_are_refused(tmp_path, project_fmus):
    """1/60 s written as 0.0166667 beside 2 ms: their largest common step is 1e-7 s, 20 000 base steps
    per 2 ms step; the error names the steps and the fix instead of running ten million ticks a second."""
    from flexfmu import load_system
    from flexfmu.importer.errors import InputError
    from flexfmu.ssp import ssd_writer as ssd

    path = ssd.write(
        tmp_path / "s.ssd",
        [
            ssd.component("a", project_fmus["Scenario"], "0.0166667"),
            ssd.component("b", project_fmus["Scenario"], "0.002"),
        ],
        stop=1.0,
    )
    with pytest.raises(InputError) as info:
        load_system(path)
    text = str(info.value)
    assert "share no step coarser than 1e-07 s (b 1/500 s, a 166667/10000000 s)" in text
    assert "fractions such as 1/60 and 1/300" in text


# -- tracebacks that became clear errors -----------------------------------------------------------------------
def _cli(tmp: Path, *args: str) -> tuple[int, str, str]:
    proc = flexfmu(*args, tmp=tmp)
    out, err = proc.communicate(timeout=300)
    return proc.returncode, out, err


def test_info_of_an_fmu_whose_model_description_has_trailing_garbage_is_a_clear_error(tmp_path, project_fmus):
    import zipfile

    bad = tmp_path / "BAD.fmu"
    with zipfile.ZipFile(project_fmus["Sensor"]) as a, zipfile.ZipFile(bad, "w") as b:
        for item in a.infolist():
            data = a.read(item)
            b.writestr(item, data + b"<garbage" if item.filename == "modelDescription.xml" else data)
    code, _, err = _cli(tmp_path, "info", str(bad))
    assert code == 2 and "Traceback" not in err
    assert "BAD.fmu" in err and "is not an FMI 2.0 or 3.0 co-simulation FMU" in err


def test_info_of_an_fmu_with_an_illegal_causality_and_variability_is_a_clear_error(tmp_path, capsys):
    """A finding of tests/test_fuzz.py: fmpy raises a plain Exception for a parameter declared
    continuous, which `flexfmu info` let through as a traceback."""
    from flexfmu.cli import main

    fmu = tmp_path / "Odd.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr(
            "modelDescription.xml",
            '<fmiModelDescription fmiVersion="2.0" modelName="Odd" guid="{0}"><CoSimulation modelIdentifier="Odd"/>'
            '<ModelVariables><ScalarVariable name="k" valueReference="0" causality="parameter" '
            'variability="continuous"><Real start="1"/></ScalarVariable></ModelVariables>'
            "<ModelStructure/></fmiModelDescription>",
        )
    assert main(["info", str(fmu)]) == 2
    err = capsys.readouterr().err
    assert (
        f"{fmu}: file: is not an FMI 2.0 or 3.0 co-simulation FMU" in err
        and 'illegal combination of causality="parameter"' in err
    )


def test_a_system_file_with_bytes_not_of_its_encoding_is_a_clear_error(tmp_path, capsys):
    """A finding of tests/test_fuzz.py: one byte 0x80 in an .ssd made lxml raise OSError, which
    `flexfmu validate` let through as a traceback."""
    from flexfmu.cli import main

    text = (PROJECT / "systems" / "demo" / "sensor_chain.ssd").read_bytes()
    bad = tmp_path / "bad.ssd"
    bad.write_bytes(text.replace(b"Demo system", b"Demo \x80system", 1))
    assert main(["validate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}: file: cannot be read as XML" in err and "Fix: save it as UTF-8" in err


@pytest.mark.integration
@pytest.mark.parametrize(
    "change, message",
    [
        ('<ssv:Parameter name="table">', '<ssv:Parameter nam="table">'),  # an inline parameter without its name
        ('<fx:Stepping stepSize="1/60"/>', '<fx:Stepping stepSize="1/60"> x</fx:Stepping>'),  # text in an annotation
    ],
)
def test_a_nameless_parameter_or_text_in_an_annotation_is_a_clear_error(tmp_path, capsys, change, message):
    """Findings of tests/test_fuzz.py (nightly): both were a TypeError or IndexError traceback."""
    from flexfmu.cli import main

    text = (PROJECT / "systems" / "demo" / "sensor_chain.ssd").read_text()
    old, new = change, message
    assert old in text
    bad = tmp_path / "bad.ssd"
    bad.write_text(text.replace(old, new, 1).replace('source="../../', f'source="{PROJECT}/'))
    assert main(["validate", str(bad)]) == 2
    assert f"{bad}: " in capsys.readouterr().err


def test_validate_of_an_fmu_says_a_system_is_expected(tmp_path, project_fmus):
    code, _, err = _cli(tmp_path, "validate", str(project_fmus["Sensor"]))
    assert code == 2 and "Traceback" not in err
    assert "is an FMU, where a system (.ssd or .ssp) is expected" in err and "flexfmu info" in err


def test_an_ssp_archive_exports_anew(tmp_path, project_fmus):
    from flexfmu import load_system
    from flexfmu.ssp.export import export_ssp

    first = export_ssp(EXPERIMENT1, tmp_path / "e1.ssp")
    code, _, err = _cli(tmp_path, "export", str(first), "--ssp", str(tmp_path / "again.ssp"))
    assert code == 0, err
    again = load_system(tmp_path / "again.ssp")
    assert again.components["arm"].parameters["tip_mass"] == 1.69


def test_an_unwritable_plot_or_archive_is_a_clear_error_before_any_work(tmp_path, project_fmus):
    """/sys exists, is a folder and passes os.access for root, and refuses every new file: the
    checks made before a run create and remove one there, so nothing runs."""
    code, _, err = _cli(
        tmp_path,
        "run",
        str(EXPERIMENT1),
        "--stop-time",
        "0.1",
        "--output",
        str(tmp_path / "r.csv"),
        "--plot",
        "/sys/x.png",
    )
    assert code == 2 and "Traceback" not in err
    assert "/sys/x.png: --plot: its folder takes no new file" in err
    assert not (tmp_path / "r.csv").exists()
    code, _, err = _cli(tmp_path, "export", str(EXPERIMENT1), "--ssp", "/sys/x.ssp")
    assert code == 2 and "Traceback" not in err and "/sys/x.ssp: --ssp: its folder takes no new file" in err


def test_a_damaged_sweep_index_names_the_file_and_the_fix(tmp_path, project_fmus):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "index.csv").write_bytes(b"\x00\xff garbage, not an index\nmore garbage\n")
    code, _, err = _cli(
        tmp_path,
        "sweep",
        str(EXPERIMENT1),
        "--grid",
        "arm.tip_mass=1.15",
        "--stop-time",
        "0.05",
        "--out",
        str(tmp_path / "out"),
        "--workers",
        "1",
    )
    assert code == 2 and "Traceback" not in err and "error: run" not in err
    assert "index.csv" in err and "Fix: delete it (the sweep then runs its runs again)" in err


def _rss_mib() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def test_200_instances_of_one_fmu_one_after_another_keep_memory_bounded(project_fmus, tmp_path):
    """A fresh instance each time, of one FMU loaded once (as a master restarting a component):
    instantiate, step, free, 200 times in one process. What the first 20 leave in memory, the next
    180 do not add to beyond a few MiB: a freed instance keeps nothing. (Unloading the library itself
    is another matter: tests/test_runtime2.py; benchmarks/fmi3_calls.py measures it.)"""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    fmu = project_fmus["Sensor"]
    md = read_model_description(str(fmu))
    folder = extract(str(fmu), str(tmp_path / "sensor"))
    out = [v.valueReference for v in md.modelVariables if v.name == "measured_value"]
    slave = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier="Sensor", instanceName="sensor")
    rss = []
    try:
        for _ in range(200):
            slave.instantiate()
            slave.setupExperiment(startTime=0.0)
            slave.enterInitializationMode()
            slave.exitInitializationMode()
            for n in range(10):
                slave.doStep(n * 0.01, 0.01)
            assert len(slave.getReal(out)) == 1
            slave.terminate()
            slave.fmi2FreeInstance(slave.component)  # the instance, not the library (fmpy's freeInstance frees both)
            rss.append(_rss_mib())
    finally:
        slave.freeLibrary()
    assert rss[-1] - rss[19] < 8.0, f"RSS {rss[19]:.1f} MiB after 20 instances, {rss[-1]:.1f} MiB after 200"


def test_four_sweeps_into_four_folders_at_once_all_complete(tmp_path, project_fmus):
    """Four `flexfmu sweep` at once on a 2-core machine, two workers each: every one finishes its
    runs, each index holds its own, and no run of one lands in another's folder."""
    demo = PROJECT / "systems" / "demo" / "sensor_chain.ssd"
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    procs = [
        flexfmu(
            "sweep",
            str(demo),
            "--grid",
            f"vision.delay=0.0{k},0.0{k + 4}",
            "--seeds",
            "2",
            "--stop-time",
            "1",
            "--workers",
            "2",
            "--out",
            str(tmp_path / f"sweep{k}"),
            tmp=scratch,
        )  # fmt: skip
        for k in range(4)
    ]
    for k, proc in enumerate(procs):
        stdout, stderr = proc.communicate(timeout=600)
        assert proc.returncode == 0 and "4 runs (0 already done, 4 run, 0 failed)" in stdout, stderr
        with open(tmp_path / f"sweep{k}" / "index.csv", newline="") as f:
            index = list(csv.DictReader(f))
        assert {r["vision.delay"] for r in index} == {f"0.0{k}", f"0.0{k + 4}"} and len(index) == 4
        assert len(list((tmp_path / f"sweep{k}" / "runs").glob("*.npz"))) == 4


def _altered(fmu: Path, out: Path, change) -> Path:
    """A copy of `fmu` with `change(name, data) -> data` applied to each entry."""
    import zipfile

    with zipfile.ZipFile(fmu) as a, zipfile.ZipFile(out, "w") as b:
        for item in a.infolist():
            b.writestr(item, change(item.filename, a.read(item)))
    return out


@pytest.mark.parametrize(
    "old, new, said",
    [
        (b' instantiationToken="', b' token="', "no instantiationToken, which instantiating it needs"),
        (b' modelIdentifier="Sensor"', b"", "names no modelIdentifier"),
    ],
)
def test_an_fmi3_description_without_its_token_or_identifier_is_refused_when_loading(
    tmp_path, fmi3_fmus, old, new, said
):
    """Issue 44: the first passed validate and failed at instantiation with a NoneType error, the
    second was said to lack a binary that is there."""
    from flexfmu.ssp import ssd_writer

    def change(name, data):
        return data.replace(old, new, 1) if name == "modelDescription.xml" else data

    fmu = _altered(fmi3_fmus["Sensor"], tmp_path / "Sensor.fmu", change)
    system = ssd_writer.write(tmp_path / "s.ssd", [ssd_writer.component("s", fmu, "0.01")])
    code, _, err = _cli(tmp_path, "validate", str(system))
    assert code == 2 and said in err and "Traceback" not in err


@pytest.mark.parametrize("version", [2, 3])
def test_a_truncated_binary_is_a_failure_naming_it_not_a_traceback(tmp_path, project_fmus, fmi3_fmus, version):
    from flexfmu.ssp import ssd_writer

    source = (project_fmus if version == 2 else fmi3_fmus)["Sensor"]

    def change(name, data):
        return data[:4096] if name.endswith("/Sensor.so") else data

    fmu = _altered(source, tmp_path / "Sensor.fmu", change)
    system = ssd_writer.write(tmp_path / "s.ssd", [ssd_writer.component("s", fmu, "0.01")], stop=0.1)
    code, _, err = _cli(tmp_path, "run", str(system))
    assert code == 1 and "Traceback" not in err
    assert "loading binaries/.../Sensor.so" in err and "Sensor.so is truncated: its headers reach byte" in err


@pytest.mark.parametrize("entry", ["/tmp/flexfmu_written_by_an_fmu", "../../flexfmu_written_by_an_fmu"])
def test_an_fmu_with_an_entry_outside_its_folder_is_refused_at_load(tmp_path, project_fmus, entry):
    """Issue 44: an absolute-path entry was a bare Exception traceback, after "running ..."."""
    import shutil
    import zipfile

    from flexfmu.ssp import ssd_writer

    fmu = Path(shutil.copy(project_fmus["Sensor"], tmp_path / "Sensor.fmu"))
    with zipfile.ZipFile(fmu, "a") as z:
        z.writestr(zipfile.ZipInfo(entry), b"written")
    system = ssd_writer.write(tmp_path / "s.ssd", [ssd_writer.component("s", fmu, "0.01")])
    code, out, err = _cli(tmp_path, "run", str(system), "--stop-time", "0.1")
    assert code == 2 and f"its archive holds an entry {entry!r}, which would be unpacked outside" in err
    assert "running" not in out and "Traceback" not in err
    assert (
        not Path("/tmp/flexfmu_written_by_an_fmu").exists()
        and not (tmp_path.parent / "flexfmu_written_by_an_fmu").exists()
    )


def test_an_output_that_is_a_fifo_or_a_device_is_refused_before_any_work(tmp_path):
    """Issue 44: --output to a FIFO blocked the run opening it (a signal could not end it)."""
    from flexfmu.importer.errors import InputError
    from flexfmu.master.outputs import output_file

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for path, option in ((fifo, "--output"), (Path("/dev/null"), "--save-state")):
        with pytest.raises(
            InputError, match=rf"{path}: {option}: is not a regular file \(a FIFO, a device or a socket\)"
        ):
            output_file(path, option)


@pytest.mark.parametrize(
    "args, said",
    [
        (["export", "{system}", "--fmu", "{ssv}"], "{ssv}: --fmu: is the input {ssv}: writing would destroy it"),
        (["export", "{system}", "--ssp", "{fmu}"], "{fmu}: --ssp: is the input {fmu}: writing would destroy it"),
        (["run", "{system}", "--stop-time", "0.1", "--output", "{ssv}"], "--output: is the input {ssv}"),
        (["run", "{system}", "--stop-time", "0.1", "--save-state", "{fmu}"], "--save-state: is the input {fmu}"),
        (["run", "{system}", "--stop-time", "0.1", "--plot", "{ssv}.png", "--output", "{ssv}.png"],
         "--plot: is also given as --output: one would overwrite the other"),
    ],
    ids=["export over a parameter file", "export over an FMU", "output over a parameter file",
         "state over an FMU", "two outputs one file"],
)  # fmt: skip
def test_no_output_is_written_over_an_input_of_the_run(tmp_path, project_fmus, args, said):
    """Issue 44: `export --fmu` over the system's encoder.ssv replaced it with the FMU, exit 0; every
    output is now checked against every file the run reads: the system, its .ssv files, its FMUs."""
    import hashlib
    import shutil

    folder = tmp_path / "paper_b"
    shutil.copytree(EXPERIMENT1.parent, folder)
    fmu = Path(shutil.copy(project_fmus["Sensor"], tmp_path / "Sensor.fmu"))
    system = folder / "experiment1.ssd"
    text = system.read_text().replace('source="../../build/fmus/', f'source="{project_fmus["Sensor"].parent}/')
    system.write_text(text.replace(f'source="{project_fmus["Sensor"]}"', f'source="{fmu}"'))
    ssv = folder / "encoder.ssv"
    before = {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in (ssv, fmu, system)}
    values = {"system": str(system), "ssv": str(ssv), "fmu": str(fmu)}
    code, _, err = _cli(tmp_path, *(a.format(**values) for a in args))
    assert code == 2 and said.format(**values) in err, err
    assert {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in before} == before
