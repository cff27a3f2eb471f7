"""The in-memory result of a run: a time vector and named signals."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import ComponentFailure


@dataclass
class Result:
    system: str
    time: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str]
    failure: ComponentFailure | None = None
    csv: Path | None = None
    warnings: list[str] = field(default_factory=list)
    # wall seconds of each phase that ran: instantiate (fmi2Instantiate to fmi2EnterInitializationMode,
    # parameters set), initialize (initial values settled, fmi2ExitInitializationMode), step, terminate
    # (FMUs terminated and freed, observers finished); a failed run has those up to the failure
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.failure is None

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal {name!r}; recorded: {', '.join(self.signals)}") from None

    def __contains__(self, name: str) -> bool:
        return name in self.signals

    def at(self, name: str, time: float) -> float:
        """The value of `name` at `time` (the last sample at or before it)."""
        i = int(np.searchsorted(self.time, time + 1e-12, side="right")) - 1
        if i < 0:
            raise ValueError(f"{time} s is before the first sample at {self.time[0]} s")
        return float(self.signals[name][i])
