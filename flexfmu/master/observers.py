"""Observers only read: they record the values the algorithm moved at each tick."""
from __future__ import annotations

import math
from pathlib import Path
from typing import IO, Sequence

import numpy as np

from .errors import ComponentFailure
from .system import Value


class Observer:
    """Sees the variables it asked for at every recorded tick; never writes."""

    def setup(self, names: Sequence[str]) -> None:
        self.names = list(names)

    def step_complete(self, time: float, values: Sequence[Value]) -> None:
        raise NotImplementedError

    def finish(self, failure: ComponentFailure | None) -> None:
        """Called once at the end, also when the run failed."""


class MemoryObserver(Observer):
    """Keeps every recorded row in memory, for the Python API: 8 bytes per value and sample.

    Rows arrive as Python lists (the hot path only appends); every BLOCK rows they are packed into
    one float64 array, so that at most BLOCK rows are ever held as Python objects."""

    BLOCK = 1024

    def setup(self, names: Sequence[str]) -> None:
        super().setup(names)
        self._blocks: list[np.ndarray] = []  # (rows, 1 + len(names)): time, then the values
        self._rows: list[list[Value]] = []

    def step_complete(self, time: float, values: Sequence[Value]) -> None:
        self._rows.append([time, *values])
        if len(self._rows) == self.BLOCK:
            self._pack()

    def _pack(self) -> None:
        if self._rows:
            self._blocks.append(np.array(self._rows, dtype=float).reshape(len(self._rows), 1 + len(self.names)))
            self._rows = []

    def arrays(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        self._pack()
        data = np.concatenate(self._blocks) if self._blocks else np.zeros((0, 1 + len(self.names)))
        self._blocks = [data]
        return data[:, 0].copy(), {n: data[:, i + 1] for i, n in enumerate(self.names)}


class CsvObserver(Observer):
    """Writes `time,component.variable,...` rows as it goes, flushed every simulated second and at the end.

    Booleans are written as 0 and 1. A failed run ends with a line starting '# FAILED'.
    """

    def __init__(self, path: Path):
        self.path = Path(path)
        self._file: IO[str] | None = None
        self._next_flush = -math.inf

    def setup(self, names: Sequence[str]) -> None:
        super().setup(names)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "w", newline="")
        self._file.write(",".join(["time", *names]) + "\n")
        self._file.flush()

    def step_complete(self, time: float, values: Sequence[Value]) -> None:
        self._file.write(repr(time) + "," + ",".join(repr(float(v)) for v in values) + "\n")
        if time >= self._next_flush:
            self._file.flush()
            self._next_flush = math.floor(time) + 1.0

    def finish(self, failure: ComponentFailure | None) -> None:
        if self._file is None:
            return
        if failure is not None:
            self._file.write(f"# FAILED at t={failure.time:.9g} s: {failure}\n".replace("\n", " ").rstrip() + "\n")
        self._file.close()
        self._file = None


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
        return {"instants": len(self.lateness), "overruns": int(np.count_nonzero(late > self.tolerance)),
                "max_lateness_s": float(late.max()), "p99_lateness_s": float(np.percentile(late, 99)),
                "median_lateness_s": float(np.median(late))}
