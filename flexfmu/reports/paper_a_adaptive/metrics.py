"""What each run is measured by: the sweeps' metrics over a run's result."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .cases import (
    AFTER_SWAP,
    CATCH,
    IMPULSE,
    IMPULSE_HZ,
    LET_GO,
    RELEASE,
    RELOCK_HZ,
    SECOND_DROP,
    SECOND_HZ,
    SLEW_HZ,
    SLEW_RELEASE,
    hz_of,
)


def _schedules(result: Any) -> np.ndarray:
    """The times at which the supervisor scheduled a design (its adaptations count rose)."""
    return result.time[np.nonzero(np.diff(result["supervisor.adaptations"]) > 0)[0] + 1]


def _identified_again(name: str, result: Any, event: float, true_hz: float) -> float:
    """'readaptation_delay' (the first schedule from `event` on) or 'readapted_error_percent' (the final
    estimate against `true_hz`, if a schedule came after `event`)."""
    after = _schedules(result)
    after = after[after >= event]
    if name == "readaptation_delay":
        return float(after[0] - event) if len(after) else math.inf
    return _error_percent(result, true_hz) if len(after) else math.nan


@dataclass(frozen=True)
class ReadaptMetric:
    """One number of an adaptive_length_change run: the second adaptation, and any other."""

    name: str
    names = (
        "adaptations",
        "at_the_catch",
        "readaptation_delay",
        "readapted_error_percent",
        "within_5_deg_after_second_drop",
    )

    def __call__(self, result: Any, params: Mapping[str, Any]) -> float:
        t = result.time
        if self.name == "adaptations":
            return float(result["supervisor.adaptations"][-1])
        if self.name == "at_the_catch":  # false: between the first drop's adaptation window and the second drop
            switches = _schedules(result)
            return float(np.sum((switches > RELEASE + 4.0) & (switches < SECOND_DROP)))
        if self.name in ("readaptation_delay", "readapted_error_percent"):
            return _identified_again(self.name, result, SECOND_DROP, SECOND_HZ)
        if self.name == "within_5_deg_after_second_drop":
            out = t[(t > SECOND_DROP) & (np.degrees(np.abs(result["arm.pendulum_angle"])) > 5)]
            return float(out[-1] - SECOND_DROP) if len(out) else 0.0
        raise ValueError(self.name)


@dataclass(frozen=True)
class RelockMetric:
    """One number of an adaptive_relock run (or of the same catch, the supervisor not told of it)."""

    name: str
    let_go: float = LET_GO
    true_hz: float = RELOCK_HZ  # of the pendulum let go (changed while held, if relocked_length is set)
    names = (
        "adaptations",
        "rigid_after_catch",
        "false_while_held",
        "readaptation_delay",
        "readapted_error_percent",
        "payload_while_held_mm",
        "payload_after_let_go_mm",
    )

    def __call__(self, result: Any, params: Mapping[str, Any]) -> float:
        t, let_go = result.time, self.let_go
        if self.name == "adaptations":
            return float(result["supervisor.adaptations"][-1])
        if self.name == "rigid_after_catch":
            rigid = t[(t >= CATCH) & (result["controller.active_design_length"] == 0)]
            return float(rigid[0] - CATCH) if len(rigid) and rigid[0] < let_go else math.inf
        if self.name == "false_while_held":  # any schedule after the catch's own, before the let-go
            switches = _schedules(result)
            return float(np.sum((switches > CATCH + 0.05) & (switches < let_go)))
        if self.name in ("readaptation_delay", "readapted_error_percent"):
            return _identified_again(self.name, result, let_go, self.true_hz)
        if self.name == "payload_while_held_mm":
            return float(1000 * np.max(np.abs(result["arm.payload_position"][(t >= CATCH) & (t < let_go)])))
        if self.name == "payload_after_let_go_mm":
            return float(1000 * np.max(np.abs(result["arm.payload_position"][t >= let_go])))
        raise ValueError(self.name)


def _first_adaptation(result: Any) -> float:
    """When the supervisor first adapted (inf: never)."""
    adapted = result["supervisor.adapted"] > 0
    return float(result.time[np.argmax(adapted)]) if adapted.any() else math.inf


def _error_percent(result: Any, true_hz: float) -> float:
    """The final pendulum estimate's frequency error (%) against `true_hz` (NaN: no pendulum estimated)."""
    est = result["supervisor.pendulum_length_estimate"][-1]
    return float(100 * (hz_of(est) - true_hz) / true_hz) if est > 0 else math.nan


def _within_5_deg_after(result: Any, t_adapt: float) -> float:
    """From the adaptation at `t_adapt` to the last time the pendulum is outside 5 deg (inf: no adaptation)."""
    out = result.time[np.degrees(np.abs(result["arm.pendulum_angle"])) > 5]
    return float(out[-1] - t_adapt) if len(out) and math.isfinite(t_adapt) else math.inf


@dataclass(frozen=True)
class DropMetric:
    """One number of an adaptive-drop run (see `names`)."""

    name: str
    detection: str = "esprit.detected"  # the signal whose first rise after the release is the detection
    names = (
        "detection_delay",
        "adaptation_delay",
        "frequency_error_percent",
        "within_5_deg_after_swap",
        "pendulum_after_swap_deg",
        "payload_error_mm",
        "payload_after_swap_mm",
        "payload_swap_throw_mm",
        "adapted",
        "readaptations",
    )

    def __call__(self, result: Any, params: Mapping[str, Any]) -> float:
        t = result.time
        after = t >= RELEASE
        detected = result[self.detection] > 0
        t_adapt = _first_adaptation(result)
        if self.name == "detection_delay":
            return float(t[after][np.argmax(detected[after])] - RELEASE) if detected[after].any() else math.inf
        if self.name == "adaptation_delay":
            return float(t_adapt - RELEASE)
        if self.name == "adapted":
            return float(math.isfinite(t_adapt))
        if self.name == "readaptations":  # false here: the pendulum never changes
            return float(max(result["supervisor.adaptations"][-1] - 1, 0))
        if self.name == "frequency_error_percent":
            return _error_percent(result, hz_of(float(params["arm.pendulum_length"])))
        if self.name == "within_5_deg_after_swap":
            return _within_5_deg_after(result, t_adapt)
        if self.name == "pendulum_after_swap_deg":
            if not math.isfinite(t_adapt):
                return math.inf
            return float(np.degrees(np.max(np.abs(result["arm.pendulum_angle"][t >= t_adapt + AFTER_SWAP]))))
        if self.name == "payload_error_mm":
            return float(1000 * np.max(np.abs(result["arm.payload_position"][t >= t[-1] - 2.0])))
        if self.name == "payload_after_swap_mm":
            if not math.isfinite(t_adapt):
                return math.inf
            return float(1000 * np.max(np.abs(result["arm.payload_position"][t >= t_adapt + AFTER_SWAP])))
        if self.name == "payload_swap_throw_mm":  # how far the swap throws the payload: in the AFTER_SWAP s after it
            if not math.isfinite(t_adapt):
                return math.inf
            window = (t >= t_adapt) & (t < t_adapt + AFTER_SWAP)
            return float(1000 * np.max(np.abs(result["arm.payload_position"][window])))
        raise ValueError(self.name)


@dataclass(frozen=True)
class ReferenceMetric:
    """The dynamic design for the true pendulum from the start (no identification): what the
    adaptive run could reach at best. `payload_error_mm` as in DropMetric; `within_5_deg_after_release`;
    `payload_after_swap_mm` from the release + 2 s + AFTER_SWAP (the adaptive runs swap about 2 s after it)."""

    name: str
    names = ("within_5_deg_after_release", "payload_error_mm", "payload_after_swap_mm")

    def __call__(self, result: Any, params: Mapping[str, Any]) -> float:
        t = result.time
        if self.name == "within_5_deg_after_release":
            out = t[np.degrees(np.abs(result["arm.pendulum_angle"])) > 5]
            return float(out[-1] - RELEASE) if len(out) else 0.0
        if self.name == "payload_error_mm":
            return float(1000 * np.max(np.abs(result["arm.payload_position"][t >= t[-1] - 2.0])))
        if self.name == "payload_after_swap_mm":
            return float(1000 * np.max(np.abs(result["arm.payload_position"][t >= RELEASE + 2.0 + AFTER_SWAP])))
        raise ValueError(self.name)


def _stats(rows: list[dict], names: tuple[str, ...]) -> dict[str, dict[str, float]]:
    stats = {}
    for n in names:
        v = np.array([r["metrics"][n] for r in rows], dtype=float)
        stats[n] = {
            "median": float(np.median(v)) if len(v) else math.nan,
            "worst": float(np.max(np.abs(v))) if len(v) else math.nan,
        }
    return stats


@dataclass(frozen=True)
class ImpulseMetric:
    """One number of the disturbance test (adaptive_disturbance.ssd's experiment): 'false' 1 if the
    supervisor adapted before the push at IMPULSE, on a pendulum not yet excited (the push on it
    locked at 1 s, its let-go hanging still at 4 s); 'delay' and 'error_percent' of the first
    adaptation after that push."""

    name: str
    names = ("false", "delay", "error_percent")

    def __call__(self, result: Any, params: Mapping[str, Any]) -> float:
        first = _first_adaptation(result)
        if self.name == "false":
            return float(first < IMPULSE)
        if self.name == "delay":
            return float(first - IMPULSE)
        if self.name == "error_percent":
            return _error_percent(result, IMPULSE_HZ)
        raise ValueError(self.name)


@dataclass(frozen=True)
class SlewMetric:
    """One number of a drop during the 60 cm slew (adaptive_drop_slew.ssd's experiment): after its let-go at 1 s."""

    name: str
    names = ("adaptation_delay", "frequency_error_percent", "within_5_deg_after_swap", "payload_error_end_mm")

    def __call__(self, result: Any, params: Mapping[str, Any]) -> float:
        t_adapt = _first_adaptation(result)
        if self.name == "adaptation_delay":
            return float(t_adapt - SLEW_RELEASE)
        if self.name == "frequency_error_percent":
            return _error_percent(result, SLEW_HZ)
        if self.name == "within_5_deg_after_swap":
            return _within_5_deg_after(result, t_adapt)
        if self.name == "payload_error_end_mm":
            return float(1000 * abs(result["arm.payload_position"][-1] - result["scenario.signal_1"][-1]))
        raise ValueError(self.name)
