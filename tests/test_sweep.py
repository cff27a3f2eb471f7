"""Sweeps: grid by seeds on local workers and on a Dask LocalCluster, resumable, failures kept."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from flexfmu import sweep
from flexfmu.importer.errors import InputError
from flexfmu.ssp import ssd_writer as ssd
from flexfmu.sweeps import SignalMetric, parse_metric, read_index

METRICS = {
    "max_vision": SignalMetric("max", "vision.measured_value"),
    "final_ramp": SignalMetric("final", "ramp.signal_1"),
}


def system(tmp_path: Path, fmus: dict, test_fmus: dict | None = None) -> Path:
    comps = [
        ssd.component("ramp", fmus["Scenario"], "0.01", table="0 0; 1 1", interpolation="linear"),
        ssd.component("vision", fmus["Sensor"], "0.01", delay=0.0),
    ]
    conns = ["ramp.signal_1->vision.true_value"]
    if test_fmus:
        comps.append(ssd.component("faulty", test_fmus["Faulty"], "0.01"))
        conns.append("ramp.signal_1->faulty.u")
    return ssd.write(tmp_path / "sweep.ssd", comps, conns, stop=0.5)


def test_local_sweep_runs_the_grid_by_seeds_and_stores_every_run(tmp_path, project_fmus):
    out = tmp_path / "out"
    r = sweep(
        system(tmp_path, project_fmus),
        {"vision.gain": [1.0, 2.0], "vision.noise_std": [0.0, 0.01]},
        3,
        out=out,
        metrics=METRICS,
        workers=2,
        progress=False,
    )
    assert len(r.rows) == 12 and r.ran == 12 and not r.failed
    index = read_index(out)
    assert [row["vision.gain"] for row in index] == ["1.0"] * 6 + ["2.0"] * 6
    for row in index:
        data = np.load(out / "runs" / f"{row['run']}.npz")
        assert data["time"][-1] == pytest.approx(0.5)
        gain, noise = float(row["vision.gain"]), float(row["vision.noise_std"])
        vision = data["signal:vision.measured_value"]
        assert float(row["max_vision"]) == pytest.approx(vision.max())
        if noise == 0:
            assert vision.max() == pytest.approx(gain * 0.5)
    noisy = [row["max_vision"] for row in index if row["vision.noise_std"] == "0.01" and row["vision.gain"] == "1.0"]
    assert len(set(noisy)) == 3  # three seeds, three noises


def test_a_grid_of_points_varies_parameters_together(tmp_path, project_fmus):
    """A sequence of mappings is the points themselves, not a product: two points, two seeds, four
    runs; the same point named as a one-value product is the same run (same name, reused)."""
    path, out = system(tmp_path, project_fmus), tmp_path / "out"
    points = [{"vision.gain": 1.0, "vision.offset": 0.0}, {"vision.gain": 2.0, "vision.offset": 0.5}]
    r = sweep(path, points, 2, out=out, metrics=METRICS, workers=1, progress=False)
    assert len(r.rows) == 4 and not r.failed
    index = read_index(out)
    assert [(row["vision.gain"], row["vision.offset"]) for row in index] == [("1.0", "0.0")] * 2 + [("2.0", "0.5")] * 2
    for row in index:
        top = np.load(out / "runs" / f"{row['run']}.npz")["signal:vision.measured_value"].max()
        assert top == pytest.approx(float(row["vision.gain"]) * 0.5 + float(row["vision.offset"]))
    again = sweep(
        path, {"vision.gain": [2.0], "vision.offset": [0.5]}, 2, out=out, metrics=METRICS, workers=1, progress=False
    )
    assert (again.ran, again.skipped) == (0, 2)


def test_sweep_resumes_skipping_completed_runs_and_redoing_missing_ones(tmp_path, project_fmus):
    path, out = system(tmp_path, project_fmus), tmp_path / "out"
    first = sweep(path, {"vision.gain": [1.0, 2.0]}, 2, out=out, metrics=METRICS, workers=1, progress=False)
    again = sweep(path, {"vision.gain": [1.0, 2.0]}, 2, out=out, metrics=METRICS, workers=1, progress=False)
    assert (again.ran, again.skipped) == (0, 4)
    assert [r["metrics"] for r in again.rows] == [r["metrics"] for r in first.rows]
    (out / "runs" / f"{first.rows[1]['run']}.npz").unlink()
    third = sweep(path, {"vision.gain": [1.0, 2.0]}, 2, out=out, metrics=METRICS, workers=1, progress=False)
    assert (third.ran, third.skipped) == (1, 3)


def test_a_metric_added_since_is_computed_not_left_nan(tmp_path, project_fmus):
    """The same sweep again with one more metric: its runs are redone for it (they were reported with
    NaN for it before); with the same metrics a third time, all are reused."""
    path, out = system(tmp_path, project_fmus), tmp_path / "out"
    sweep(
        path,
        {"vision.gain": [1.0, 2.0]},
        1,
        out=out,
        metrics={"max_vision": METRICS["max_vision"]},
        workers=1,
        progress=False,
    )
    again = sweep(path, {"vision.gain": [1.0, 2.0]}, 1, out=out, metrics=METRICS, workers=1, progress=False)
    assert (again.ran, again.skipped) == (2, 0)
    assert [r["metrics"]["final_ramp"] for r in again.rows] == [pytest.approx(0.5)] * 2
    third = sweep(path, {"vision.gain": [1.0, 2.0]}, 1, out=out, metrics=METRICS, workers=1, progress=False)
    assert (third.ran, third.skipped) == (0, 2)


def test_failed_runs_are_recorded_and_the_sweep_goes_on(tmp_path, project_fmus, test_fmus):
    path, out = system(tmp_path, project_fmus, test_fmus), tmp_path / "out"
    r = sweep(path, {"faulty.fail_at": [0.2, 10.0]}, 2, out=out, metrics=METRICS, workers=2, progress=False)
    status = {(row["parameters"]["faulty.fail_at"], row["seed"]): row["status"] for row in r.rows}
    assert status == {(0.2, 0): "failed", (0.2, 1): "failed", (10.0, 0): "ok", (10.0, 1): "ok"}
    failed = [row for row in read_index(out) if row["status"] == "failed"]
    assert all("100% broken" in row["error"] for row in failed)
    data = np.load(out / "runs" / f"{r.failed[0]['run']}.npz")  # rows up to the failure are kept
    assert data["time"][-1] == pytest.approx(0.2)
    again = sweep(path, {"faulty.fail_at": [0.2, 10.0]}, 2, out=out, metrics=METRICS, workers=1, progress=False)
    assert (again.ran, again.skipped) == (2, 2)  # only the failed ones are redone


def test_interrupted_sweep_keeps_finished_runs(tmp_path, project_fmus):
    path, out = system(tmp_path, project_fmus), tmp_path / "out"
    seen = []

    def interrupt(outcome):
        seen.append(outcome)
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sweep(path, {"vision.gain": [1.0, 2.0, 3.0]}, 1, out=out, workers=1, progress=False, on_result=interrupt)
    assert [row["status"] for row in read_index(out)].count("ok") == 2
    resumed = sweep(path, {"vision.gain": [1.0, 2.0, 3.0]}, 1, out=out, workers=1, progress=False)
    assert (resumed.ran, resumed.skipped) == (1, 2)


def test_bad_grid_value_is_refused_before_anything_runs(tmp_path, project_fmus):
    with pytest.raises(InputError, match="vision.seed"):
        sweep(system(tmp_path, project_fmus), {"vision.seed": [1, "two"]}, 1, out=tmp_path / "out", progress=False)
    assert not (tmp_path / "out" / "runs").exists()


def test_metric_specifications():
    assert parse_metric("rms:arm.tip_angle")[1] == SignalMetric("rms", "arm.tip_angle")
    with pytest.raises(InputError, match="--metric arm.tip_angle: not of the form KIND:COMPONENT.VARIABLE"):
        parse_metric("arm.tip_angle")
    with pytest.raises(InputError, match="--metric median:x.y: metric kind 'median': use final, max, min, mean or rms"):
        parse_metric("median:x.y")
    with pytest.raises(ValueError, match="use final, max, min, mean or rms"):
        SignalMetric("median", "x.y")


def test_dask_local_cluster_gives_the_same_index_as_local_workers(tmp_path, project_fmus):
    distributed = pytest.importorskip("distributed")
    path = system(tmp_path, project_fmus)
    grid = {"vision.noise_std": [0.0, 0.01]}
    local = sweep(path, grid, 2, out=tmp_path / "local", metrics=METRICS, workers=2, progress=False)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        remote = sweep(
            path, grid, 2, out=tmp_path / "dask", metrics=METRICS, scheduler=cluster.scheduler_address, progress=False
        )
    assert remote.ran == local.ran == 4
    with open(tmp_path / "local" / "index.csv") as a, open(tmp_path / "dask" / "index.csv") as b:
        assert list(csv.reader(a)) == list(csv.reader(b))
    assert all(math.isfinite(r["metrics"]["max_vision"]) for r in remote.rows)


TIE_SCRIPT = """
import multiprocessing, sys, threading, time

from flexfmu import sweeps


def worker(parent, ready):
    sweeps._worker_signals(parent)
    ready.set()
    time.sleep(300)


if __name__ == "__main__":
    import os

    context = multiprocessing.get_context("spawn")
    ready = context.Event()
    started = []

    def start():  # as multiprocessing's pool starts replacement workers: from a thread that then ends
        p = context.Process(target=worker, args=(os.getpid(), ready))
        p.start()
        started.append(p.pid)
        ready.wait(120)  # the worker has tied itself to its parent while this thread lives

    thread = threading.Thread(target=start)
    thread.start()
    thread.join()
    print(started[0], flush=True)
    time.sleep(300)
"""


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads processes from /proc (Linux)")
def test_a_worker_outlives_the_thread_that_started_it_and_leaves_with_its_process(tmp_path):
    """A sweep's worker is tied to the sweep's process, not to the thread that started it: the
    pool's thread that starts replacement workers ends when the pool closes, and workers that left
    with it (the parent-death signal follows threads) hung the pool's finalizer on its queue lock."""
    import os
    import signal
    import subprocess
    import sys
    import time

    script = tmp_path / "tie.py"
    script.write_text(TIE_SCRIPT)
    quiet = {"PYTHONWARNINGS": "ignore::UserWarning:multiprocessing.resource_tracker"}  # the killed helper's Event
    parent = subprocess.Popen(
        [sys.executable, str(script)], stdout=subprocess.PIPE, text=True, env={**os.environ, **quiet}
    )
    try:
        child = int(parent.stdout.readline())
        time.sleep(1.0)  # the thread that started it has ended
        assert _alive(child), "the worker left when the thread that started it ended"
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
        deadline = time.monotonic() + 10
        while _alive(child) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(child), "the worker outlived the sweep's process"
    finally:
        parent.kill()


def test_a_worker_s_stderr_writes_nothing_once_the_sweep_s_process_is_gone():
    """A worker whose result found the parent's pipe closed would print a BrokenPipeError's
    traceback: once the parent is gone its stderr drops the text and the worker leaves."""
    import io

    from flexfmu.sweeps import _QuietOnceOrphaned

    stream, left, parent_gone = io.StringIO(), [], [False]

    def leave() -> None:
        left.append(True)
        raise SystemExit(0)  # os._exit in a worker

    quiet = _QuietOnceOrphaned(stream, lambda: parent_gone[0], leave)
    quiet.write("progress\n")
    parent_gone[0] = True
    with pytest.raises(SystemExit):
        quiet.write("Traceback (most recent call last):\n")
    assert stream.getvalue() == "progress\n" and left == [True]
