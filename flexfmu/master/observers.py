"""Observers only read: they record the values the algorithm moved at each tick."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from time import monotonic
from typing import IO

import numpy as np

from ..importer.errors import InputError, Problem
from ..importer.system import Value
from .errors import ComponentFailure, OutputFailure
from .interrupt import RunInterrupted


class Observer:
    """Sees the variables it asked for at every recorded tick; never writes."""

    def setup(self, names: Sequence[str]) -> None:
        self.names = list(names)

    def step_complete(self, time: float, values: Sequence[Value]) -> None:
        raise NotImplementedError

    def finish(self, failure: ComponentFailure | RunInterrupted | None) -> None:
        """Called once at the end, also when the run failed or was interrupted."""


class MemoryObserver(Observer):
    """Keeps every recorded row in memory, for the Python API: 8 bytes per value and sample.

    Rows arrive as Python lists (the hot path only appends); every BLOCK rows they are packed into
    float64: into one array reserved for the rows the run can record at most (`reserve`; its pages
    are touched only as rows arrive), else into blocks joined at the end. At most BLOCK rows are
    ever held as Python objects."""

    BLOCK = 1024
    RESERVE_LIMIT = 2 * 2**30  # bytes: a longer run records into blocks (joined at the end: twice the rows)

    def setup(self, names: Sequence[str]) -> None:
        super().setup(names)
        self._blocks: list[np.ndarray] = []  # (rows, 1 + len(names)): time, then the values
        self._rows: list[list[Value]] = []
        self._data: np.ndarray | None = None
        self._count = 0

    def reserve(self, rows: int) -> None:
        """The run records at most `rows` rows."""
        if not self._blocks and not self._rows and 0 < rows * (1 + len(self.names)) * 8 <= self.RESERVE_LIMIT:
            self._data, self._count = np.empty((rows, 1 + len(self.names))), 0

    def step_complete(self, time: float, values: Sequence[Value]) -> None:
        self._rows.append([time, *values])
        if len(self._rows) == self.BLOCK:
            self._pack()

    def _pack(self) -> None:
        if not self._rows:
            return
        block = np.array(self._rows, dtype=float).reshape(len(self._rows), 1 + len(self.names))
        self._rows = []
        if self._data is not None and self._count + len(block) <= len(self._data):
            self._data[self._count : self._count + len(block)] = block
            self._count += len(block)
            return
        if self._data is not None:  # more rows than reserved: on in blocks
            self._blocks, self._data = [self._data[: self._count]], None
        self._blocks.append(block)

    def arrays(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        self._pack()
        if self._data is not None:
            data = self._data[: self._count]
        else:
            data = np.concatenate(self._blocks) if self._blocks else np.zeros((0, 1 + len(self.names)))
            self._blocks = [data]
        return data[:, 0].copy(), {n: data[:, i + 1] for i, n in enumerate(self.names)}


class CsvObserver(Observer):
    """Writes `time,component.variable,...` rows as it goes, flushed every simulated second, at
    least every WALL_FLUSH s of wall time, and at the end.

    Booleans are written as 0 and 1. A failed run ends with a line starting '# FAILED', an interrupted
    one with '# INTERRUPTED at t=... by SIGNAL'. A run killed outright (SIGKILL, a crash) leaves every
    row computed up to WALL_FLUSH s before, and its file may end in a row cut short: a last line
    without its newline is no row.
    """

    WALL_FLUSH = 0.5  # s

    def __init__(self, path: Path):
        self.path = Path(path)
        self._file: IO[str] | None = None
        self._next_flush = -math.inf
        self._next_wall_flush = -math.inf

    def setup(self, names: Sequence[str]) -> None:
        super().setup(names)
        try:  # before any FMU is instantiated: a file that cannot be written stops nothing half-way
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = file = open(self.path, "w", newline="")
            file.write(",".join(["time", *names]) + "\n")
            file.flush()
        except OSError as e:
            self._file = None
            raise InputError(
                Problem(
                    str(self.path),
                    "--output",
                    f"cannot be written: {e.strerror}",
                    "give a file in a folder you can write, on a disk with room",
                )
            ) from None
        self._whole = file.tell()  # bytes on disk that end with a whole row

    def step_complete(self, time: float, values: Sequence[Value]) -> None:
        file: IO[str] = self._file  # type: ignore[assignment]  # open from setup to finish, when rows come
        try:
            file.write(repr(time) + "," + ",".join(repr(float(v)) for v in values) + "\n")
            if time >= self._next_flush or monotonic() >= self._next_wall_flush:
                file.flush()
                self._whole = file.tell()
                self._next_flush = math.floor(time) + 1.0
                self._next_wall_flush = monotonic() + self.WALL_FLUSH
        except OSError as e:  # a disk that filled: keep the whole rows written so far
            why = e.strerror or str(e)
            self._cut(time, why)
            raise OutputFailure(self.path, time, why) from None

    def _cut(self, time: float, why: str) -> None:
        """Close the file after its last whole row and try to add the failure line."""
        file, self._file = self._file, None
        try:
            if file is not None:
                file.close()
        except OSError:
            pass
        try:
            if self.path.is_file():
                os.truncate(self.path, self._whole)
                with open(self.path, "a") as f:
                    f.write(f"# FAILED at t={time:.9g} s: writing {self.path} failed: {why}\n")
        except OSError:
            pass

    def finish(self, failure: ComponentFailure | RunInterrupted | None) -> None:
        if self._file is None:
            return
        try:
            if isinstance(failure, RunInterrupted):
                self._file.write(f"# INTERRUPTED at t={failure.time:.9g} s by {failure.signum.name}\n")
            elif failure is not None:
                self._file.write(f"# FAILED at t={failure.time:.9g} s: {failure}\n".replace("\n", " ").rstrip() + "\n")
            self._file.close()
            self._file = None
        except OSError as e:
            when = failure.time if failure is not None and failure.time is not None else math.nan
            self._cut(when, e.strerror or str(e))


class SummaryObserver(Observer):
    """What the CLI prints after a run, gathered as the rows go by (no row is kept): the row count
    and last time, the final value of every signal, when each of `booleans` first turned true, and
    for each (signal, bound) of `settle` from when on it stayed within ±bound."""

    def __init__(self, booleans: Sequence[str] = (), settle: Sequence[tuple[str, float]] = ()):
        self._booleans, self.settle = list(booleans), list(settle)

    def setup(self, names: Sequence[str]) -> None:
        super().setup(names)
        index = {n: i for i, n in enumerate(names)}
        self._watched = [(n, index[n]) for n in self._booleans if n in index]
        self._bounded = [(n, index[n], bound) for n, bound in self.settle if n in index]
        self.rows, self.first_time, self.last_time = 0, math.nan, math.nan
        self.final: Sequence[Value] = []
        self.first_true: dict[str, float | None] = {n: None for n, _ in self._watched}
        self.settled_from: dict[str, float | None] = {n: None for n, _, _ in self._bounded}  # None: still outside

    def step_complete(self, time: float, values: Sequence[Value]) -> None:
        if not self.rows:
            self.first_time = time  # the start time, or the saved time of a resumed run
        self.rows += 1
        self.last_time, self.final = time, values
        for name, i in self._watched:
            if self.first_true[name] is None and values[i] > 0.5:  # type: ignore[operator]  # a Boolean
                self.first_true[name] = time
        for name, i, bound in self._bounded:
            if abs(values[i]) > bound:  # type: ignore[arg-type]  # a number
                self.settled_from[name] = None
            elif self.settled_from[name] is None:
                self.settled_from[name] = time


class RealTimePacer(Observer):
    """Holds the run to wall time: simulated time advances `factor` times as fast as the clock.

    At each recorded instant it waits until the wall clock reaches it; an instant reached late by
    more than `tolerance` seconds is an overrun. `summary()` gives the lateness statistics."""

    def __init__(self, factor: float = 1.0, tolerance: float = 0.002):
        if not factor > 0:
            raise ValueError(f"real-time factor {factor!r}: must be > 0")
        self.factor, self.tolerance = factor, tolerance
        self._t0: float | None = None
        self._wall0 = 0.0
        self.lateness: list[float] = []

    def step_complete(self, time: float, values: Sequence[Value]) -> None:
        import time as clock

        if self._t0 is None:
            self._t0, self._wall0 = time, clock.perf_counter()
            return
        target = self._wall0 + (time - self._t0) / self.factor
        now = clock.perf_counter()
        if now < target:
            clock.sleep(target - now)
            now = clock.perf_counter()
        self.lateness.append(now - target)

    def summary(self) -> dict[str, float]:
        late = np.array(self.lateness) if self.lateness else np.zeros(1)
        return {
            "instants": len(self.lateness),
            "overruns": int(np.count_nonzero(late > self.tolerance)),
            "max_lateness_s": float(late.max()),
            "p99_lateness_s": float(np.percentile(late, 99)),
            "median_lateness_s": float(np.median(late)),
        }
