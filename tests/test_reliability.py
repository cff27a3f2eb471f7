"""Bad inputs and faults, tried from outside as a careless or hostile user would (issue 18): each
gives a clear error with its exit code, loses nothing recorded, never hangs, leaves nothing behind."""
from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

PROJECT = Path(__file__).resolve().parent.parent
EXPERIMENT1 = PROJECT / "systems" / "paper_b" / "experiment1.ssd"


def flexfmu(*args: str, tmp: Path, **kwargs) -> subprocess.Popen:
    """`python -m flexfmu ARGS` with its temporary folders in `tmp` (to see what it leaves)."""
    env = {**os.environ, "TMPDIR": str(tmp)}
    return subprocess.Popen([sys.executable, "-m", "flexfmu", *args], cwd=PROJECT, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kwargs)


def wait_for(condition, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError("timed out waiting")
        time.sleep(0.05)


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
    proc = flexfmu("sweep", str(EXPERIMENT1), "--grid", "arm.tip_mass=1.15,1.69,2.93", "--seeds", "6",
                   "--stop-time", "4", "--workers", "2", "--out", str(out), tmp=scratch)

    def finished() -> int:
        with open(out / "index.csv", newline="") as f:
            return sum(r["status"] == "ok" for r in csv.DictReader(f)) if (out / "index.csv").exists() else 0
    wait_for(lambda: (out / "index.csv").exists() and finished() >= 1, timeout=120)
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


def test_a_finished_sweep_leaves_no_extraction_folders(tmp_path, project_fmus):
    out, scratch = tmp_path / "sweep", tmp_path / "tmp"
    scratch.mkdir()
    proc = flexfmu("sweep", str(EXPERIMENT1), "--grid", "arm.tip_mass=1.15,2.93", "--stop-time", "0.2",
                   "--workers", "2", "--out", str(out), tmp=scratch)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    assert list(scratch.iterdir()) == []
