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
    """Keeps every recorded row in memory, for the Python API."""

    def setup(self, names: Sequence[str]) -> None:
        super().setup(names)
        self.times: list[float] = []
        self.rows: list[list[float]] = []

    def step_complete(self, time: float, values: Sequence[Value]) -> None:
        self.times.append(time)
        self.rows.append(values)  # a fresh row each tick (Execution builds it); converted in arrays()

    def arrays(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        data = np.array(self.rows, dtype=float).reshape(len(self.rows), len(self.names))
        return np.array(self.times), {n: data[:, i] for i, n in enumerate(self.names)}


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
