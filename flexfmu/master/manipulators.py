"""Manipulators write, and only at step start: scenario events are data applied here."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from ..importer.system import Event, Ref, Value

_EPS = 1e-9


class Manipulator:
    def step_commencing(self, time: float, write: Callable[[Ref, Value], None]) -> None:
        raise NotImplementedError


class ScenarioManipulator(Manipulator):
    """Applies each event at the first step start at or after its time."""

    def __init__(self, events: Sequence[Event]):
        self._events = sorted(events, key=lambda e: e.time)
        self._next = 0
        self.applied: list[tuple[float, Event]] = []

    def step_commencing(self, time: float, write: Callable[[Ref, Value], None]) -> None:
        while self._due(time):
            e = self._events[self._next]
            write(e.target, e.value)
            self.applied.append((time, e))
            self._next += 1

    def skip_until(self, time: float) -> None:
        """Mark the events at or before `time` as applied already (a run resumed from a state
        saved at `time`, whose FMU states hold their effect)."""
        while self._due(time):
            self._next += 1

    def _due(self, time: float) -> bool:
        """Whether the next event not yet applied falls at or before `time`."""
        return self._next < len(self._events) and self._events[self._next].time <= time + _EPS
