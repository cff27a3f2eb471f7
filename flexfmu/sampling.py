"""The sample instants of a sampled model, and which of them a communication step contains.

A sampled model (`Model.sampled`: a discrete-time controller or identifier) acts only at
t_k = start + k * period. An importer may step it with any communication step h:

- a step [t, t + h) runs every sample instant it contains, in order, with the inputs held as the
  importer set them at t;
- outputs are those of the last sample instant until the next one: at a sample instant a model
  with direct feedthrough computes them from the inputs of that instant, as it does when stepped
  at its period.

A step equal to the period therefore runs exactly the calls a step-by-period importer makes.
No FMI in here: the FMU slaves (FMI 2.0 and later 3.0) drive a model through this.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

# Two times closer than this many periods are the same instant: the importer's time may carry the
# rounding of repeated additions (1e-6 of 1/60 s is 17 ns; 1e6 additions of 2 ms drift 1e-10 s).
TOLERANCE = 1e-6


@dataclass
class SampleClock:
    """Sample instants start + k * period; `next` is the index of the first one not yet run."""

    start: float
    period: float
    next: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.period) and self.period > 0):
            raise ValueError(f"sample period {self.period!r} s: give a finite time > 0")

    def instant(self, k: int) -> float:
        return self.start + k * self.period

    def at_next(self, time: float) -> bool:
        """Whether `time` is the next sample instant (so outputs there follow the inputs there)."""
        return abs(time - self.instant(self.next)) <= TOLERANCE * self.period

    def one_period(self, time: float, step_size: float) -> bool:
        """Whether [time, time + step_size) is exactly the next sample's period: the step a
        step-by-period importer makes, run as one plain step of the model."""
        period = self.period  # at_next(time), inlined: this runs on every step of a sampled model
        return abs(step_size - period) <= 1e-9 * period and abs(time - (self.start + self.next * period)) <= (
            TOLERANCE * period
        )

    def none_due(self, time: float, step_size: float) -> bool:
        """Whether no sample instant not yet run falls in [time, time + step_size): `due` is empty."""
        period = self.period
        return self.start + self.next * period >= time + step_size - TOLERANCE * period

    def due(self, time: float, step_size: float) -> list[float]:
        """The sample instants in [time, time + step_size) not yet run, oldest first: the first
        is `time` itself when `time` is a sample instant (the importer's time, to the bit)."""
        end = time + step_size - TOLERANCE * self.period
        instants = []
        k = self.next
        while self.instant(k) < end:
            instants.append(self.instant(k))
            k += 1
        if instants and self.at_next(time):
            instants[0] = time
        return instants
