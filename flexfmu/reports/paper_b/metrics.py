"""What each run is measured by: when an estimate reaches its band and stays, and the first convergence."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .cases import BANDS, HIT_TIME, IDENTIFIERS


def convergence_time(time: np.ndarray, estimate: np.ndarray, mass: float, band: float) -> float:
    """The first time from which |estimate − mass| ≤ band·mass holds to the end; inf if it does not."""
    outside = np.abs(np.asarray(estimate) - mass) > band * mass
    if not outside.any():
        return float(time[0])
    last = int(np.nonzero(outside)[0][-1])
    return float(time[last + 1]) if last + 1 < len(time) else math.inf


@dataclass(frozen=True)
class ConvergenceTime:
    """Sweep metric: the convergence time of one identifier into one band (true mass from the run's parameters)."""

    identifier: str
    band: float
    start: float = 0.0  # the identifier's identify_from where the sweep does not set it (the system's)

    def __call__(self, result: Any, params: Mapping[str, Any]) -> float:
        """Counted from the identifier's first sample (the hit, in experiment type 3)."""
        start = float(params.get(f"{self.identifier}.identify_from", self.start))
        return (
            convergence_time(
                result.time, result[f"{self.identifier}.mass_estimate"], float(params["arm.tip_mass"]), self.band
            )
            - start
        )


@dataclass(frozen=True)
class FirstConvergence:
    """Sweep metric: time of the algebraic identifier's first convergence (eqs 17-18), or its error then (%)."""

    what: str  # "time" or "error_percent"

    def __call__(self, result: Any, params: Mapping[str, Any]) -> float:
        count = result["algebraic.convergence_count"]
        if not np.any(count > 0):
            return math.inf if self.what == "time" else math.nan
        first = int(np.argmax(count > 0))
        if self.what == "time":
            return float(result.time[first])
        mass = float(params["arm.tip_mass"])
        return float(100 * abs(result["algebraic.mass_estimate"][first] - mass) / mass)


def metrics(experiment: int) -> dict[str, Any]:
    """The sweeps' metrics; experiment type 3's identifiers start at the hit, as its system binds."""
    start = HIT_TIME if experiment == 3 else 0.0
    found: dict[str, Any] = {f"{i}:{int(100 * b)}": ConvergenceTime(i, b, start) for i in IDENTIFIERS for b in BANDS}
    return {**found, "reset:time": FirstConvergence("time"), "reset:error_percent": FirstConvergence("error_percent")}
