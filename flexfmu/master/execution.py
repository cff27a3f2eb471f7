"""An execution: the step loop. At each tick the manipulators write (at step start), then the
algorithm moves the values of t_n, lets the observers read them, and steps the components. A step
that fails therefore leaves the row of its start time recorded."""

from __future__ import annotations

import signal
from collections.abc import Callable, Sequence

from ..importer.system import Ref
from .algorithm import FixedStepAlgorithm
from .interrupt import RunInterrupted
from .manipulators import Manipulator
from .observers import Observer


class Execution:
    def __init__(
        self,
        algorithm: FixedStepAlgorithm,
        recorded: Sequence[Ref],
        observers: Sequence[Observer],
        manipulators: Sequence[Manipulator],
        start_tick: int = 0,
    ):
        self.algorithm = algorithm
        self.observers = list(observers)
        self.manipulators = list(manipulators)
        self._row = algorithm.recorder(recorded)
        self.n = start_tick
        self._stopped: signal.Signals | None = None

    @property
    def time(self) -> float:
        return self.algorithm.time_of(self.n)

    def _observe(self, t: float) -> None:
        row = self._row()
        for o in self.observers:
            o.step_complete(t, row)

    def step(self) -> None:
        """One tick: manipulators write, then the algorithm moves, lets the observers read, steps."""
        for m in self.manipulators:
            m.step_commencing(self.time, self.algorithm.write)
        self.algorithm.do_step(self.n, self._observe)
        self.n += 1

    def stop(self, signum: signal.Signals = signal.SIGINT) -> None:
        """Stop at the next tick boundary, raising RunInterrupted there (a signal handler, another
        thread). The components are never stopped half-way through a step."""
        self._stopped = signal.Signals(signum)

    def simulate_until(self, n_end: int, progress: Callable[[float], None] | None = None) -> None:
        """Step to tick `n_end`, then record the final instant."""
        every = max(1, n_end // 200)
        while self.n < n_end:
            if self._stopped is not None:
                raise RunInterrupted(self._stopped, self.time)
            self.step()
            if progress is not None and self.n % every == 0:
                progress(self.n / n_end)
        for m in self.manipulators:
            m.step_commencing(self.time, self.algorithm.write)
        self.algorithm.do_step(n_end, self._observe)
