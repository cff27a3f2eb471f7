"""An execution: the step loop. Manipulators write at step start, the algorithm moves values,
observers read what was moved (the values of t_n), then the algorithm steps the components.
A step that fails therefore leaves the row of its start time recorded."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from . import interrupt
from .algorithm import FixedStepAlgorithm
from .manipulators import Manipulator
from .observers import Observer


class Execution:
    def __init__(
        self,
        algorithm: FixedStepAlgorithm,
        recorded_slots: Sequence[int],
        observers: Sequence[Observer],
        manipulators: Sequence[Manipulator],
    ):
        self.algorithm = algorithm
        self.observers = list(observers)
        self.manipulators = list(manipulators)
        self._slots = list(recorded_slots)
        self.n = 0

    @property
    def time(self) -> float:
        return self.algorithm.time_of(self.n)

    def _record(self, t: float) -> None:
        values = self.algorithm.values
        row = [values[s] for s in self._slots]
        for o in self.observers:
            o.step_complete(t, row)

    def step(self) -> None:
        """One tick: manipulators write, values move, observers record t_n, due components step."""
        t = self.time
        for m in self.manipulators:
            m.step_commencing(t, self.algorithm.write)
        due = self.algorithm.transfer(self.n)
        if due:
            self._record(t)
        self.algorithm.step(self.n, due)
        self.n += 1

    def simulate_until(self, n_end: int, progress: Callable[[float], None] | None = None) -> None:
        """Step to tick `n_end`, then record the final instant."""
        every = max(1, n_end // 200)
        while self.n < n_end:
            if interrupt.pending is not None:  # a signal arrived: stop at this tick boundary
                interrupt.check(self.time)
            self.step()
            if progress is not None and self.n % every == 0:
                progress(self.n / n_end)
        for m in self.manipulators:
            m.step_commencing(self.time, self.algorithm.write)
        self.algorithm.transfer(n_end)
        self._record(self.time)
