"""Sweeps: one system over the cartesian product of a parameter grid and noise seeds.

A grid is a mapping of parameter to values (their cartesian product), or a sequence of mappings,
each one point (for parameters that vary together).

Every run is a co-simulation in a worker process (FMUs hold an interpreter and native state, so an
instance is never shared between runs in flight), locally in a process pool whose workers are
replaced every `recycle` runs, or on an existing Dask cluster (`scheduler="tcp://host:port"`; the
workers need the project installed at the same paths).

On disk, in `out`:
  runs/<run>.npz   time and every recorded signal of one run (numpy.load), with its parameters,
  index.csv        one row per run in plan order: run, status, seed, the grid's parameters, the
                   metrics, the error of a failed run (readable by numpy, pandas or a spreadsheet).
A run's name is a hash of the system's files, its FMUs, the parameters, the seed, the stop time and
the project version. Running the same sweep again skips the runs that completed and redoes the
failed and missing ones, and those that lack a metric asked for now; a run that fails is recorded
and the sweep goes on; the index is rewritten after every run, so an interrupted sweep keeps every
finished run.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import itertools
import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .master import interrupt

Metric = Callable[[Any, Mapping[str, Any]], float]
Grid = Mapping[str, Sequence[Any]] | Sequence[Mapping[str, Any]]


@dataclass(frozen=True)
class SignalMetric:
    """A picklable metric of one recorded signal: final, max, min, mean or rms."""

    kind: str
    signal: str

    def __post_init__(self) -> None:
        if self.kind not in ("final", "max", "min", "mean", "rms"):
            raise ValueError(f"metric kind {self.kind!r}: use final, max, min, mean or rms")

    def __call__(self, result: Any, params: Mapping[str, Any]) -> float:
        x = np.asarray(result[self.signal], dtype=float)
        if x.size == 0:
            return math.nan
        kinds: dict[str, Callable[[], Any]] = {
            "final": lambda: x[-1],
            "max": x.max,
            "min": x.min,
            "mean": x.mean,
            "rms": lambda: np.sqrt(np.mean(x * x)),
        }
        return float(kinds[self.kind]())


def parse_metric(text: str) -> tuple[str, Metric]:
    """'final:arm.tip_angle' -> ('final:arm.tip_angle', SignalMetric); InputError for anything else."""
    from .importer.errors import InputError, Problem

    kind, sep, signal = text.partition(":")
    try:
        if not sep or not signal:
            raise ValueError("not of the form KIND:COMPONENT.VARIABLE")
        return text, SignalMetric(kind, signal)
    except ValueError as e:
        raise InputError(
            Problem(
                "command line",
                f"--metric {text}",
                str(e),
                "write e.g. final:arm.tip_angle (final, max, min, mean or rms of a recorded signal)",
            )
        ) from None


@dataclass(frozen=True)
class RunSpec:
    system: str
    parameters: dict[str, Any]
    seed: int | None
    stop_time: float | None
    outputs: tuple[str, ...] | None
    metrics: dict[str, Metric]
    out: str
    run: str


@dataclass
class SweepResult:
    out: Path
    rows: list[dict[str, Any]] = field(default_factory=list)
    ran: int = 0
    skipped: int = 0

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r["status"] != "ok"]


def _hash_files(paths: Iterable[Path]) -> str:
    h = hashlib.sha256()
    for p in sorted(set(paths)):
        h.update(str(p.name).encode() + b"\0" + p.read_bytes())
    return h.hexdigest()


def grid_points(grid: Grid) -> tuple[list[str], list[dict[str, Any]]]:
    """The parameter names and the points of a grid (see the module's documentation)."""
    if isinstance(grid, Mapping):
        names = list(grid)
        return names, [dict(zip(names, values)) for values in itertools.product(*(grid[n] for n in names))] or [{}]
    points = [dict(point) for point in grid] or [{}]
    return list(dict.fromkeys(name for point in points for name in point)), points


def plan(
    system: str | Path, grid: Grid, seeds: int | Sequence[int], stop_time: float | None = None
) -> tuple[list[tuple[dict[str, Any], int | None, str]], Any]:
    """The runs (parameters, seed, run name) of a sweep, checked against the system before anything
    runs, and the system's description."""
    from .api import build_and_load
    from .importer.errors import InputError, Problem
    from .ssp import load_system

    system = Path(system)
    if isinstance(seeds, int) and seeds < 1:
        raise InputError(
            Problem(
                "sweep",
                "--seeds",
                f"{seeds} seeds: a sweep runs each grid point once per seed",
                "give --seeds 1 or more",
            )
        )
    seed_list = list(range(seeds)) if isinstance(seeds, int) else list(seeds)
    _, combos = grid_points(grid)
    desc = build_and_load(system, stop_time=stop_time, parameters=combos[0], seed=seed_list[0] if seed_list else None)
    for combo in combos[1:]:  # every grid point must be valid: bad input never half-runs
        load_system(system, stop_time=stop_time, parameters=combo)
    files = [system, *desc.parameter_files, *(c.source for c in desc.components.values())]
    base = _hash_files(files) + __version__ + repr(stop_time)
    runs = []
    seeds_or_none: list[int | None] = [*seed_list] if seed_list else [None]
    for combo, seed in itertools.product(combos, seeds_or_none):
        key = hashlib.sha256((base + json.dumps(combo, sort_keys=True, default=str) + repr(seed)).encode())
        runs.append((combo, seed, key.hexdigest()[:16]))
    return runs, desc


def _check_metrics(metrics: Mapping[str, Metric], outputs: Sequence[str] | None, desc: Any) -> None:
    """A metric of a signal that no run records is found now, not after every run."""
    from .importer.errors import InputError, Problem
    from .master.run import recordable

    recorded = list(outputs) if outputs else recordable(desc)
    unknown = [
        (name, m.signal) for name, m in metrics.items() if isinstance(m, SignalMetric) and m.signal not in recorded
    ]
    if unknown:
        raise InputError(
            [
                Problem(
                    str(desc.path),
                    f"--metric {name}",
                    f"{signal!r} is not recorded",
                    f"measure one of: {', '.join(recorded)}",
                )
                for name, signal in unknown
            ]
        )


def _rss_kb() -> int:
    try:
        with open("/proc/self/status") as f:
            return next(int(line.split()[1]) for line in f if line.startswith("VmRSS:"))
    except (OSError, StopIteration):
        return -1


def execute_run(spec: RunSpec) -> dict[str, Any]:
    """Run one point of the sweep (in a worker) and store its signals; never raises."""
    from .api import run_system

    started = time.perf_counter()
    out: dict[str, Any] = {"run": spec.run, "status": "ok", "error": "", "metrics": {}}
    try:
        result = run_system(
            spec.system,
            stop_time=spec.stop_time,
            parameters=spec.parameters,
            seed=spec.seed,
            outputs=list(spec.outputs) if spec.outputs else None,
            check=False,
        )
        if result.failure is not None:
            out["status"], out["error"] = "failed", str(result.failure)
        for name, metric in spec.metrics.items():
            try:
                out["metrics"][name] = float(metric(result, spec.parameters))
            except Exception as e:
                out["metrics"][name] = math.nan
                out["status"], out["error"] = "failed", f"metric {name}: {type(e).__name__}: {e}"
        runs = Path(spec.out) / "runs"
        runs.mkdir(parents=True, exist_ok=True)
        partial = runs / f"{spec.run}.part.npz"
        arrays: dict[str, Any] = {
            "time": result.time,
            "parameters": json.dumps(spec.parameters, default=str),
            "seed": -1 if spec.seed is None else spec.seed,
            **{f"signal:{n}": v for n, v in result.signals.items()},
        }
        np.savez_compressed(partial, **arrays)
        os.replace(partial, runs / f"{spec.run}.npz")
    except Exception as e:  # bad input reaches here only if the system changed since planning
        out["status"], out["error"] = "failed", f"{type(e).__name__}: {e}"
    out["wall_s"] = time.perf_counter() - started
    out["rss_kb"] = _rss_kb()
    return out


def _write_index(
    path: Path,
    rows: list[dict[str, Any]],
    params: list[str],
    metrics: list[str],
    earlier: Sequence[dict[str, str]] = (),
) -> None:
    """index.csv: this sweep's rows, then the `earlier` rows of the file that this sweep does not
    plan (another grid into the same folder), with their own columns."""
    others = [k for r in earlier for k in r if k not in ("run", "status", "seed", "error", *params, *metrics)]
    columns = ["run", "status", "seed", *params, *metrics, *dict.fromkeys(others), "error"]
    partial = path.with_suffix(".part")
    with open(partial, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            w.writerow(
                [
                    r["run"],
                    r["status"],
                    "" if r["seed"] is None else r["seed"],
                    *(r["parameters"].get(p, "") for p in params),
                    *(repr(r["metrics"].get(m, math.nan)) for m in metrics),
                    *("" for _ in dict.fromkeys(others)),
                    r["error"],
                ]
            )
        for r in earlier:
            w.writerow([r.get(c, "") for c in columns])
    os.replace(partial, path)


def _finished(npz: Path) -> bool:
    """The run's file is whole: a truncated archive (an interrupted write) has no central directory."""
    try:
        with np.load(npz) as data:
            return "time" in data.files
    except Exception:
        return False


@contextlib.contextmanager
def _only_sweep_into(out: Path) -> Iterator[None]:
    """One sweep at a time writes into `out` (index.csv would lose the rows of the other)."""
    import fcntl

    from .importer.errors import InputError, Problem

    with open(out / ".sweep.lock", "w") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise InputError(
                Problem(
                    str(out),
                    "--out",
                    "another sweep is writing into this folder",
                    "wait for it to finish, or give another --out",
                )
            ) from None
        yield


def read_index(out: str | Path) -> list[dict[str, str]]:
    """The rows of OUT/index.csv (none when there is no such file); a file that is no sweep index
    (damaged, or another program's) is an InputError naming it and the fix."""
    from .importer.errors import InputError, Problem

    path = Path(out) / "index.csv"
    if not path.is_file():
        return []
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except (UnicodeDecodeError, csv.Error) as e:
        rows, problem = [], f"cannot be read as CSV ({e})"
    else:
        problem = (
            ""
            if all(r.get("run") and r.get("status") for r in rows) and (not rows or {"run", "status"} <= set(rows[0]))
            else "is not a sweep's index: a row without run or status"
        )
    if problem:
        raise InputError(
            Problem(
                str(path), "index.csv", problem, "delete it (the sweep then runs its runs again) or give another --out"
            )
        )
    return rows


def _number(text: str | None) -> bool:
    """Whether an index cell holds a metric's value (a number, NaN included)."""
    try:
        float(text or "")
    except ValueError:
        return False
    return True


def _progress(done: int, total: int, failed: int, started: float) -> None:
    elapsed = time.monotonic() - started
    eta = elapsed / done * (total - done) if done else math.nan
    bar = "#" * int(30 * done / max(total, 1))
    sys.stderr.write(
        f"\r  [{bar:<30}] {done}/{total} runs, {failed} failed, {'?' if math.isnan(eta) else f'{eta:.0f} s'} left "
    )
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def _worker_signals(parent: int) -> None:
    """In a worker: SIGINT and SIGHUP (sent to the whole process group by a terminal) are the
    parent's to handle, which then ends the pool with SIGTERM. SIGTERM removes the worker's FMU
    extraction folder and exits at once: raising would not do, since an exception inside an FMU's
    Python code is caught there and the worker would go on. The worker also leaves when `parent`,
    the sweep's process, dies (`_leave_with_the_parent`)."""
    import signal

    from .master.extractions import shared

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if hasattr(signal, "SIGHUP"):
        signal.signal(signal.SIGHUP, signal.SIG_IGN)

    def leave(signum: int, frame: Any) -> None:
        shared.close()
        os._exit(128 + signum)

    signal.signal(signal.SIGTERM, leave)
    _leave_with_the_parent(parent, lambda: leave(signal.SIGTERM, None))


def _leave_with_the_parent(parent: int, leave: Callable[[], None]) -> None:
    """Call `leave` in this worker as soon as the process `parent` ends, killed (SIGKILL) included,
    rather than let the worker finish its run and fail writing the result to a parent that is gone.

    A thread of the worker waits on a pidfd of the parent (Linux 5.3 and later). The parent-death
    signal (prctl PR_SET_PDEATHSIG) is not used: Linux sends it when the *thread* that started the
    worker ends, and multiprocessing starts replacement workers from its pool's worker-handler
    thread, which ends when the pool closes. The replacements were then killed while they held the
    pool's queue lock, and the pool's finalizer waited on that lock for ever. Where pidfds are not
    to be had, the thread polls the parent's pid once a second instead."""
    import select
    import threading

    try:
        fd: int | None = os.pidfd_open(parent)
    except (AttributeError, OSError):
        fd = None

    def gone() -> bool:
        if os.getppid() != parent:
            return True
        return fd is not None and bool(select.select([fd], [], [], 0)[0])

    def watch() -> None:
        if fd is None:
            while os.getppid() == parent:
                time.sleep(1.0)
        elif os.getppid() == parent:  # else it ended (and its pid may be another's) before the open
            select.select([fd], [], [])
        leave()

    # The main thread may find the parent gone first, writing its result to the closed pipe: what
    # multiprocessing would then print (a BrokenPipeError's traceback) is dropped and the worker leaves.
    sys.stderr = _QuietOnceOrphaned(sys.stderr, gone, leave)
    threading.Thread(target=watch, name="flexfmu-parent-watch", daemon=True).start()


class _QuietOnceOrphaned:
    """A worker's stderr that, once the sweep's process is gone, writes nothing and ends the worker."""

    def __init__(self, stream: Any, gone: Callable[[], bool], leave: Callable[[], None]):
        self._stream, self._gone, self._leave = stream, gone, leave

    def write(self, text: str) -> int:
        if self._gone():
            self._leave()
        return int(self._stream.write(text))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def _outcomes(specs: list[RunSpec], workers: int, scheduler: str | None, recycle: int) -> Iterable[dict[str, Any]]:
    if scheduler:
        from distributed import Client, as_completed

        with Client(scheduler) as client:
            futures = client.map(execute_run, specs, pure=False)
            for f in as_completed(futures):
                yield f.result()
        return
    if workers <= 1 and recycle <= 0:
        yield from map(execute_run, specs)
        return
    import multiprocessing

    # multiprocessing's resource tracker (a process of its own, started with the pool's locks) warns
    # of "leaked semaphores" when this process is killed with SIGKILL: it cleans them up, as it
    # should; the warning says nothing a user can act on, so the tracker starts without it
    quiet = "ignore::UserWarning:multiprocessing.resource_tracker"
    before = os.environ.get("PYTHONWARNINGS")
    os.environ["PYTHONWARNINGS"] = f"{before},{quiet}" if before else quiet
    try:
        pool = multiprocessing.get_context("spawn").Pool(
            max(workers, 1), initializer=_worker_signals, initargs=(os.getpid(),), maxtasksperchild=recycle or None
        )
    finally:
        if before is None:
            del os.environ["PYTHONWARNINGS"]
        else:
            os.environ["PYTHONWARNINGS"] = before
    finished = False
    try:
        outcomes, remaining = pool.imap_unordered(execute_run, specs), len(specs)
        while remaining:
            try:
                outcome = outcomes.next(timeout=0.2)
            except multiprocessing.TimeoutError:
                if interrupt.pending is not None:  # a signal: the sweep stops now (see sweep)
                    return
                continue
            remaining -= 1
            yield outcome
        finished = True
    finally:
        if finished:  # the workers leave by the normal path (and remove their extraction folders)
            pool.close()
        else:  # interrupted or failed: SIGTERM, on which each worker removes its folder and exits
            pool.terminate()
        pool.join()


def sweep(
    system: str | Path,
    grid: Grid | None = None,
    seeds: int | Sequence[int] = 1,
    *,
    out: str | Path,
    metrics: Mapping[str, Metric] | None = None,
    stop_time: float | None = None,
    outputs: Sequence[str] | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    recycle: int = 50,
    progress: bool = True,
    on_result: Callable[[dict[str, Any]], None] | None = None,
) -> SweepResult:
    """Run `system` over grid × seeds; see the module's documentation for what is stored where."""
    grid = grid or {}
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    metrics = dict(metrics or {})
    runs, desc = plan(system, grid, seeds, stop_time)
    _check_metrics(metrics, outputs, desc)
    with _only_sweep_into(out):
        params, metric_names = grid_points(grid)[0], list(metrics)
        previous = {r["run"]: r for r in read_index(out)}
        planned = {run for _, _, run in runs}
        earlier = [r for name, r in previous.items() if name not in planned]
        spec = RunSpec(
            str(Path(system).resolve()),
            {},
            0,
            stop_time,
            tuple(outputs) if outputs else None,
            metrics,
            str(out.resolve()),
            "",
        )
        rows, todo = _reuse_or_plan(runs, previous, metric_names, out, spec)
        result = SweepResult(out, skipped=len(runs) - len(todo))
        order = [run for _, _, run in runs]
        index = out / "index.csv"
        _write_index(index, [rows[r] for r in order], params, metric_names, earlier)
        try:
            _run(
                todo,
                rows,
                result,
                workers or os.cpu_count() or 1,
                scheduler,
                recycle,
                progress,
                on_result,
                lambda: _write_index(index, [rows[r] for r in order], params, metric_names, earlier),
            )
        finally:
            _write_index(index, [rows[r] for r in order], params, metric_names, earlier)
            result.rows = [rows[r] for r in order]
        return result


def _reuse_or_plan(
    runs: list[tuple[dict[str, Any], int | None, str]],
    previous: dict[str, dict[str, Any]],
    metric_names: list[str],
    out: Path,
    spec: RunSpec,
) -> tuple[dict[str, dict[str, Any]], list[RunSpec]]:
    """The index rows of `runs` (a finished run of an earlier sweep reused) and the runs to do."""
    rows: dict[str, dict[str, Any]] = {}
    todo = []
    for combo, seed, run in runs:
        old = previous.get(run)
        row = {"run": run, "status": "pending", "seed": seed, "parameters": combo, "error": "", "metrics": {}}
        # reused only if it finished and has every metric asked for now (one added since is computed by
        # running it again, not reported as NaN)
        if (
            old is not None
            and old["status"] == "ok"
            and all(_number(old.get(m)) for m in metric_names)
            and _finished(out / "runs" / f"{run}.npz")
        ):
            row.update(status="ok", metrics={m: float(old[m]) for m in metric_names})
        else:
            todo.append(replace(spec, parameters=combo, seed=seed, run=run))
        rows[run] = row
    return rows, todo


def _run(
    todo: list[RunSpec],
    rows: dict[str, dict[str, Any]],
    result: SweepResult,
    workers: int,
    scheduler: str | None,
    recycle: int,
    progress: bool,
    on_result: Callable[[dict[str, Any]], None] | None,
    write_index: Callable[[], None],
) -> None:
    """Run `todo`, recording each outcome in its row and the index as it comes; a signal stops
    after the runs under way (RunInterrupted, the finished runs kept)."""
    started, failed = time.monotonic(), 0
    for done, outcome in enumerate(_outcomes(todo, workers, scheduler, recycle), 1):
        row = rows[outcome["run"]]
        row.update(status=outcome["status"], error=outcome["error"], metrics=outcome["metrics"])
        failed += outcome["status"] != "ok"
        result.ran += 1
        write_index()
        if on_result is not None:
            on_result(outcome)
        if progress:
            _progress(done, len(todo), failed, started)
        if interrupt.pending is not None:
            break
    if interrupt.pending is not None:  # a signal (flexfmu/master/interrupt.py): the finished runs are kept
        stopped = interrupt.RunInterrupted(interrupt.pending)
        stopped.result = result
        raise stopped
