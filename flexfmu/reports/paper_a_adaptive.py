"""`flexfmu report paper-a-adaptive`: the self-tuning regulator over pendulum frequencies and noise
seeds (paper A, Figs 15-18), through flexfmu.sweep."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import project
from ..control.roots import length_of
from ..plot import pyplot, save_figure
from .paper_a_lqg import OFF_MODEL_ARMS, SENSOR_NOISE

SYSTEMS = project.SYSTEMS / "paper_a"
FREQUENCIES = (1.5, 1.75, 2.0, 2.25, 2.5)
RELEASE = 2.2
STOP = 15.0  # s: long enough for the swap's transient to settle (systems/paper_a/adaptive_drop.ssd)
AFTER_SWAP = 3.0  # s: paper A, Fig. 16, "three seconds later [after the swap] ... within two millimeters"
# plants whose arm is off the design model: paper-a-lqg's arms, as the PendulumArm's parameters
OFF_MODEL = {name: {f"arm.{prop}_factor": f for prop, f in arm.items()} for name, arm in OFF_MODEL_ARMS.items()}
OFF_MODEL_HZ = (1.5, 2.0, 2.5)
BETWEEN_HZ = (1.625, 1.875, 2.125, 2.375)  # pendulums between FREQUENCIES (and between the bank's designs)
EXAMPLE_HZ = 2.0  # the drop Figs 15 and 16 show


@dataclass(frozen=True)
class Pendulums:
    """The pendulum frequencies (Hz) the report runs: the tables' (`frequencies`), those between them
    (`between`), those of the plants off the design model (`off_model`), and the drop the figures show."""

    frequencies: tuple[float, ...] = FREQUENCIES
    between: tuple[float, ...] = BETWEEN_HZ
    off_model: tuple[float, ...] = OFF_MODEL_HZ
    example: float = EXAMPLE_HZ

    @classmethod
    def chosen(cls, frequencies: Sequence[float]) -> Pendulums:
        """Some of FREQUENCIES, with the BETWEEN_HZ inside their span and the OFF_MODEL_HZ among them
        (else the chosen one nearest EXAMPLE_HZ); ValueError names what is not one of FREQUENCIES."""
        unknown = [f for f in frequencies if f not in FREQUENCIES]
        if unknown or not frequencies:
            raise ValueError(
                f"pendulum frequencies {', '.join(f'{f:g}' for f in unknown) or '(none)'}: "
                f"give some of {', '.join(f'{f:g}' for f in FREQUENCIES)} Hz"
            )
        picked = tuple(sorted(set(frequencies)))
        nearest = min(picked, key=lambda f: abs(f - EXAMPLE_HZ))
        return cls(
            picked,
            tuple(f for f in BETWEEN_HZ if picked[0] < f < picked[-1]),
            tuple(f for f in OFF_MODEL_HZ if f in picked) or (nearest,),
            nearest,
        )

    def all_of_them(self) -> str:
        """The pendulums the targets are measured over, in words."""
        if len(self.frequencies) == 1:
            return "the one pendulum of the tables below"
        return (
            f"the {len(self.frequencies) + len(self.between)} pendulums from {self.frequencies[0]:g} to "
            f"{self.frequencies[-1]:g} Hz (the {len(self.frequencies)} of the tables below and the "
            f"{len(self.between)} between them)"
        )


# systems/paper_a/adaptive_length_change.ssd: 2.0 Hz dropped at 2.2 s, caught at 9 s, 1.6 Hz dropped at 10 s
CATCH, SECOND_DROP, SECOND_HZ = 9.0, 10.0, 1.6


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


def readaptation_runs(out: Path, seeds: int, workers: int | None) -> dict[str, dict[str, float]]:
    """adaptive_length_change over seeds: ReadaptMetric's median and worst."""
    from ..sweeps import sweep

    runs = sweep(
        SYSTEMS / "adaptive_length_change.ssd",
        {},
        seeds,
        out=out / "runs" / "length_change",
        metrics={n: ReadaptMetric(n) for n in ReadaptMetric.names},
        outputs=(
            "supervisor.adaptations",
            "supervisor.pendulum_length_estimate",
            "arm.pendulum_angle",
            "arm.payload_position",
        ),
        workers=workers,
    )
    return _stats([r for r in runs.rows if r["status"] == "ok"], ReadaptMetric.names)


# systems/paper_a/adaptive_relock.ssd: 2.0 Hz dropped at 2.2 s, caught at 9 s (the supervisor told), let go at 12 s
LET_GO, RELOCK_HZ = 12.0, 2.0
RELOCK_STOP = 20.0  # s, the relock and length-change systems' stop time


def scenario_of(system: str, *arm: str) -> dict[str, Any]:
    """The scenario table (and the `arm` parameters) that systems/paper_a/`system` binds: to run
    another system (the filter bank's) through the same experiment, the values read from the file."""
    from ..api import build_and_load

    components = build_and_load(SYSTEMS / system).components
    return {
        "scenario.table": components["scenario"].parameters["table"],
        **{f"arm.{name}": components["arm"].parameters[name] for name in arm},
    }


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


def relock_runs(out: Path, seeds: int, workers: int | None) -> dict[str, dict[str, dict[str, float]]]:
    """adaptive_relock over seeds, and the same catch in adaptive_length_change (not told): RelockMetric's
    median and worst."""
    from ..sweeps import sweep

    rows = {}
    for name, system, parameters, let_go, hz in (
        ("told", "adaptive_relock.ssd", {}, LET_GO, RELOCK_HZ),
        # the same catch in adaptive_length_change, whose supervisor is not told of it
        (
            "not told",
            "adaptive_length_change.ssd",
            {**scenario_of("adaptive_relock.ssd"), "arm.relocked_length": 0.0},
            LET_GO,
            RELOCK_HZ,
        ),
        # the filter bank as it ships (the let-go found in the data), and told of it
        ("filter bank", "adaptive_drop_filter_bank.ssd", scenario_of("adaptive_relock.ssd"), LET_GO, RELOCK_HZ),
        (
            "filter bank, told",
            "adaptive_drop_filter_bank.ssd",
            {**scenario_of("adaptive_relock.ssd"), "supervisor.let_go": "told"},
            LET_GO,
            RELOCK_HZ,
        ),
        # adaptive_length_change's catch at 9 s and let-go of the 1.6 Hz pendulum at 10 s
        (
            f"filter bank, {SECOND_HZ:g} Hz let go",
            "adaptive_drop_filter_bank.ssd",
            scenario_of("adaptive_length_change.ssd", "relocked_length"),
            SECOND_DROP,
            SECOND_HZ,
        ),
        (
            f"filter bank, told, {SECOND_HZ:g} Hz let go",
            "adaptive_drop_filter_bank.ssd",
            {**scenario_of("adaptive_length_change.ssd", "relocked_length"), "supervisor.let_go": "told"},
            SECOND_DROP,
            SECOND_HZ,
        ),
    ):
        runs = sweep(
            SYSTEMS / system,
            {k: [v] for k, v in parameters.items()},
            seeds,
            out=out / "runs" / f"relock_{name.replace(' ', '_').replace(',', '')}",
            metrics={n: RelockMetric(n, let_go, hz) for n in RelockMetric.names},
            outputs=(
                "supervisor.adaptations",
                "supervisor.pendulum_length_estimate",
                "arm.payload_position",
                "controller.active_design_length",
            ),
            workers=workers,
            stop_time=RELOCK_STOP,
        )
        rows[name] = _stats([r for r in runs.rows if r["status"] == "ok"], RelockMetric.names)
    return rows


OUTPUTS = (
    "arm.pendulum_angle",
    "arm.payload_position",
    "supervisor.adapted",
    "supervisor.pendulum_length_estimate",
    "supervisor.adaptations",
    "esprit.detected",
    "esprit.critical_frequency",
) + tuple(f"esprit.singular_value_{i}" for i in range(1, 7))


def hz_of(length: float) -> float:
    return math.sqrt(9.81 / length) / (2 * math.pi) if length > 0 else math.nan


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


SENSORS = ("vision_position", "vision_orientation", "hub_rate_sensor")
NOISE_FREE = {f"{sensor}.noise_std": 0.0 for sensor in SENSORS}  # the parameters of a run without sensor noise


def reference_runs(
    out: Path, seeds: int, workers: int | None, noise: bool = True, frequencies: tuple[float, ...] = FREQUENCIES
) -> dict[float, dict[str, dict[str, float]]]:
    """ReferenceMetric over `frequencies` x seeds: pendulum_release.ssd released at RELEASE with the
    controller fixed on the design for the true length, as long as the adaptive drop; with
    `noise` False the sensors are noise-free (and one seed is enough). One sweep, its points the
    frequencies (pendulum and design length vary together)."""
    from ..sweeps import sweep

    quiet = NOISE_FREE if not noise else {}
    points = [
        {
            "arm.pendulum_length": length_of(f),
            "controller.design_length": length_of(f),
            "scenario.table": f"0 0 0; {RELEASE} 0 0; {RELEASE} 0 1",
            **quiet,
        }
        for f in frequencies
    ]
    runs = sweep(
        SYSTEMS / "pendulum_release.ssd",
        points,
        seeds if noise else 1,
        out=out / "runs" / ("reference" if noise else "reference_noise_free"),
        metrics={n: ReferenceMetric(n) for n in ReferenceMetric.names},
        stop_time=STOP,
        outputs=("arm.pendulum_angle", "arm.payload_position"),
        workers=workers,
    )
    return {
        f: _stats(
            [
                r
                for r in runs.rows
                if r["status"] == "ok" and abs(r["parameters"]["arm.pendulum_length"] - length_of(f)) < 1e-12
            ],
            ReferenceMetric.names,
        )
        for f in frequencies
    }


def _stats(rows: list[dict], names: tuple[str, ...]) -> dict[str, dict[str, float]]:
    stats = {}
    for n in names:
        v = np.array([r["metrics"][n] for r in rows], dtype=float)
        stats[n] = {
            "median": float(np.median(v)) if len(v) else math.nan,
            "worst": float(np.max(np.abs(v))) if len(v) else math.nan,
        }
    return stats


IMPULSE, IMPULSE_HZ = 7.0, 2.0  # adaptive_disturbance.ssd: the push on the pad with the 2.0 Hz pendulum free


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


def drop_and_disturbance_runs(
    out: Path, seeds: int, workers: int | None, frequencies: tuple[float, ...] = FREQUENCIES
) -> tuple[Any, Any, Any]:
    """The sweeps: adaptive_drop over `frequencies` x seeds (and once without sensor noise),
    adaptive_disturbance over seeds."""
    from ..sweeps import sweep

    metrics = {n: DropMetric(n) for n in DropMetric.names}
    grid = {"arm.pendulum_length": [length_of(f) for f in frequencies]}
    drops = sweep(
        SYSTEMS / "adaptive_drop.ssd",
        grid,
        seeds,
        out=out / "runs" / "drop",
        metrics=metrics,
        outputs=OUTPUTS,
        workers=workers,
        stop_time=STOP,
    )
    quiet = sweep(
        SYSTEMS / "adaptive_drop.ssd",
        {**grid, **{f"{s}.noise_std": [0.0] for s in SENSORS}},
        1,
        out=out / "runs" / "drop_noise_free",
        metrics=metrics,
        outputs=OUTPUTS,
        workers=workers,
        stop_time=STOP,
    )
    dist = sweep(
        SYSTEMS / "adaptive_disturbance.ssd",
        {},
        seeds,
        out=out / "runs" / "disturbance",
        metrics={f"push_{n}": ImpulseMetric(n) for n in ImpulseMetric.names},
        outputs=OUTPUTS,
        workers=workers,
    )
    return drops, quiet, dist


def drop_cases(
    out: Path,
    name: str,
    cases: dict[str, dict[str, Any]],
    seeds: int,
    workers: int | None,
    system: str = "adaptive_drop.ssd",
    detection: str = "esprit.detected",
    outputs: tuple = OUTPUTS,
) -> dict[str, dict[str, dict[str, float]]]:
    """`system` (adaptive_drop) at each case's parameters (seeds each): median and worst of each
    DropMetric per case."""
    from ..sweeps import sweep

    if not cases:
        return {}
    runs = sweep(
        SYSTEMS / system,
        list(cases.values()),
        seeds,
        out=out / "runs" / name,
        metrics={n: DropMetric(n, detection) for n in DropMetric.names},
        outputs=outputs,
        workers=workers,
        stop_time=STOP,
    )
    return {
        key: _stats([r for r in runs.rows if r["status"] == "ok" and r["parameters"] == point], DropMetric.names)
        for key, point in cases.items()
    }


def off_model_runs(
    out: Path, seeds: int, workers: int | None, frequencies: tuple[float, ...] = OFF_MODEL_HZ
) -> dict[str, dict[float, dict[str, dict[str, float]]]]:
    """adaptive_drop on plants off the design model (OFF_MODEL x `frequencies` x seeds): DropMetric per case."""
    cases = {
        f"{name}@{f}": {"arm.pendulum_length": length_of(f), **change}
        for name, change in OFF_MODEL.items()
        for f in frequencies
    }
    stats = drop_cases(out, "off_model", cases, seeds, workers)
    return {name: {f: stats[f"{name}@{f}"] for f in frequencies} for name in OFF_MODEL}


def between_runs(
    out: Path, seeds: int, workers: int | None, frequencies: tuple[float, ...] = BETWEEN_HZ
) -> dict[float, dict[str, dict[str, float]]]:
    """adaptive_drop for the pendulums between the report's (`frequencies` x seeds)."""
    stats = drop_cases(
        out, "between", {str(f): {"arm.pendulum_length": length_of(f)} for f in frequencies}, seeds, workers
    )
    return {f: stats[str(f)] for f in frequencies}


FILTER_BANK_OUTPUTS = (
    "arm.pendulum_angle",
    "arm.payload_position",
    "supervisor.adapted",
    "supervisor.pendulum_length_estimate",
    "supervisor.adaptations",
    "supervisor.identifying",
)
# the controller's handover options measured on the filter bank's drops (the default carries the estimate over)
HANDOVERS = {
    "handed over, 0.5 s": {"controller.handover_time": 0.5},
    "handed over, 0.5 s, pendulum feedback ramped over 0.5 s": {
        "controller.handover_time": 0.5,
        "controller.handover_ramp": 0.5,
    },
}
SLEW_RELEASE, SLEW_HZ = 1.0, 2.0  # adaptive_drop_slew.ssd: the 2.0 Hz pendulum let go at 1 s as the slew begins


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


def filter_bank_runs(
    out: Path, seeds: int, few: int, workers: int | None, pendulums: Pendulums | None = None
) -> dict[str, Any]:
    """adaptive_drop_filter_bank.ssd as it ships, the let-go found in the data: the drops over the
    pendulums' frequencies and those between (`seeds` each, and once without sensor noise), `few` seeds
    each of the plants off the design model; and, beside them, the told variant (supervisor.let_go = told)."""
    p = pendulums or Pendulums()
    told = {"supervisor.let_go": "told"}
    points = {str(f): {"arm.pendulum_length": length_of(f)} for f in p.frequencies}
    between = {str(f): {"arm.pendulum_length": length_of(f)} for f in p.between}
    off_model = {
        f"{name}@{f}": {"arm.pendulum_length": length_of(f), **change}
        for name, change in OFF_MODEL.items()
        for f in p.off_model
    }
    drops = _filter_bank_cases(out, "drop", points, seeds, workers)
    quiet = _filter_bank_cases(out, "drop_noise_free", {k: {**p, **NOISE_FREE} for k, p in points.items()}, 1, workers)
    told_drops = _filter_bank_cases(out, "told_drop", {k: {**p, **told} for k, p in points.items()}, seeds, workers)
    found_between = _filter_bank_cases(out, "between", between, seeds, workers)
    told_between = _filter_bank_cases(
        out, "told_between", {k: {**p, **told} for k, p in between.items()}, seeds, workers
    )
    off = _filter_bank_cases(out, "off_model", off_model, few, workers)
    return {
        "drop": {f: drops[str(f)] for f in p.frequencies},
        "drop_noise_free": {f: quiet[str(f)] for f in p.frequencies},
        "between": {f: found_between[str(f)] for f in p.between},
        "told": {f: told_drops[str(f)] for f in p.frequencies},
        "told_between": {f: told_between[str(f)] for f in p.between},
        "off_model": {name: {f: off[f"{name}@{f}"] for f in p.off_model} for name in OFF_MODEL},
        **_filter_bank_experiments(out, seeds, few, workers, p.frequencies),
        "seeds": seeds,
        "few": few,
    }


def _filter_bank_cases(
    out: Path, name: str, points: dict[str, dict[str, Any]], seeds: int, workers: int | None
) -> dict[str, dict[str, dict[str, float]]]:
    return drop_cases(
        out,
        f"filter_bank_{name}",
        points,
        seeds,
        workers,
        "adaptive_drop_filter_bank.ssd",
        "supervisor.identifying",
        FILTER_BANK_OUTPUTS,
    )


def _filter_bank_experiments(
    out: Path, seeds: int, few: int, workers: int | None, frequencies: tuple[float, ...] = FREQUENCIES
) -> dict[str, Any]:
    """The filter bank's system through the other experiments: the slew (`few` seeds), the
    disturbance test (a push on the free pendulum is a let-go it finds; told, a push is none), and
    the estimates handed over at the swap."""
    from ..sweeps import sweep

    def run(name: str, scenario: str, grid: dict[str, Any], n: int, metrics: dict[str, Any], extra: tuple = ()) -> Any:
        return sweep(
            SYSTEMS / "adaptive_drop_filter_bank.ssd",
            {**{k: [v] for k, v in scenario_of(scenario, "release_angle").items()}, **grid},
            n,
            out=out / "runs" / f"filter_bank_{name}",
            metrics=metrics,
            outputs=FILTER_BANK_OUTPUTS + extra,
            workers=workers,
            stop_time=STOP,
        )

    slew = run(
        "slew", "adaptive_drop_slew.ssd", {}, few, {n: SlewMetric(n) for n in SlewMetric.names}, ("scenario.signal_1",)
    )
    pushed = run(
        "disturbance", "adaptive_disturbance.ssd", {}, seeds, {n: ImpulseMetric(n) for n in ImpulseMetric.names}
    )
    told = run(
        "told_disturbance",
        "adaptive_disturbance.ssd",
        {"supervisor.let_go": ["told"]},
        seeds,
        {"adapted": DropMetric("adapted", "supervisor.identifying")},
    )
    told_ok = [r for r in told.rows if r["status"] == "ok"]
    # the estimate handed over at the swap (LqgController handover_time, handover_ramp), with and without noise
    handover = {}
    for i, (label, change) in enumerate(HANDOVERS.items()):
        points = {str(f): {"arm.pendulum_length": length_of(f), **change} for f in frequencies}
        noise_free = {key: {**point, **NOISE_FREE} for key, point in points.items()}
        by_kind = {
            "noisy": _filter_bank_cases(out, f"handover_{i}", points, seeds, workers),
            "noise_free": _filter_bank_cases(out, f"handover_{i}_noise_free", noise_free, 1, workers),
        }
        handover[label] = {kind: {f: runs[str(f)] for f in frequencies} for kind, runs in by_kind.items()}
    return {
        "slew": _stats([r for r in slew.rows if r["status"] == "ok"], SlewMetric.names),
        "disturbance": _stats([r for r in pushed.rows if r["status"] == "ok"], ImpulseMetric.names),
        "told_disturbance": {"runs": len(told_ok), "adapted": int(sum(r["metrics"]["adapted"] for r in told_ok))},
        "handover": handover,
    }


def drop_table(
    drops: Any, frequencies: tuple[float, ...] = FREQUENCIES
) -> list[tuple[float, dict[str, dict[str, float]], int]]:
    """(frequency, median and worst of each DropMetric, runs) per pendulum frequency."""
    table = []
    for f in frequencies:
        rows = [
            r
            for r in drops.rows
            if r["status"] == "ok" and abs(r["parameters"]["arm.pendulum_length"] - length_of(f)) < 1e-12
        ]
        table.append((f, _stats(rows, DropMetric.names), len(rows)))
    return table


def _example_drop(drops: Any, hz: float) -> Any:
    """The recorded signals of the drop the figures show: `hz`, seed 0."""
    pick = next(
        r for r in drops.rows if r["seed"] == 0 and abs(r["parameters"]["arm.pendulum_length"] - length_of(hz)) < 1e-12
    )
    return np.load(drops.out / "runs" / f"{pick['run']}.npz")


def fig16_drop(out: Path, drops: Any, hz: float = EXAMPLE_HZ) -> str:
    """Fig. 16: one drop (`hz`, seed 0) under the self-tuning regulator."""
    plt = pyplot()
    d = _example_drop(drops, hz)
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 8))
    axes[0].plot(d["time"], np.degrees(d["signal:arm.pendulum_angle"]))
    axes[0].axhspan(-5, 5, color="grey", alpha=0.2)
    axes[0].set_ylabel("pendulum (deg)")
    axes[1].plot(d["time"], 1000 * d["signal:arm.payload_position"])
    axes[1].set_ylabel("payload (mm)")
    fresh = np.where(d["signal:esprit.detected"] > 0, d["signal:esprit.critical_frequency"], np.nan)
    axes[2].step(d["time"], fresh, where="post", label="critical pole (Hz), while detected")
    axes[2].step(d["time"], d["signal:esprit.detected"], where="post", label="detected")
    axes[2].step(d["time"], d["signal:supervisor.adapted"], where="post", label="adapted")
    axes[2].legend(fontsize=8)
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.axvline(RELEASE, color="k", linewidth=0.6)
        ax.grid(alpha=0.3)
    fig.suptitle(f"Fig. 16: pendulum drop ({hz:g} Hz) under the self-tuning regulator")
    return save_figure(fig, out, "fig16_drop.png")


def fig15_singular_values(out: Path, drops: Any, hz: float = EXAMPLE_HZ) -> str:
    """Fig. 15: the singular values of that drop at its first detection, and before the release."""
    plt = pyplot()
    d = _example_drop(drops, hz)
    fig, ax = plt.subplots(figsize=(6, 4))
    k = int(np.argmax(d["signal:esprit.detected"] > 0))
    sv = [d[f"signal:esprit.singular_value_{i}"][k] for i in range(1, 7)]
    before = [d[f"signal:esprit.singular_value_{i}"][int(np.argmin(np.abs(d["time"] - 2.0)))] for i in range(1, 7)]
    ax.semilogy(range(1, 7), sv, "o-", label=f"first detection, t = {d['time'][k]:.1f} s")
    ax.semilogy(range(1, 7), before, "x--", label="before the release, t = 2.0 s")
    ax.set_xlabel("singular value number")
    ax.set_ylabel("singular value of Y U-perp")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_title("Fig. 15: singular values")
    return save_figure(fig, out, "fig15_singular_values.png")


def fig17_disturbance(out: Path, dist: Any) -> str:
    """Fig. 17: the disturbance test (seed 0): impulses and a release hanging still."""
    plt = pyplot()
    drow = next(r for r in dist.rows if r["seed"] == 0)
    d = np.load(dist.out / "runs" / f"{drow['run']}.npz")
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    axes[0].plot(d["time"], np.degrees(d["signal:arm.pendulum_angle"]))
    axes[0].set_ylabel("pendulum (deg)")
    axes[1].plot(d["time"], 1000 * d["signal:arm.payload_position"], label="payload (mm)")
    axes[1].step(d["time"], 10 * d["signal:supervisor.adapted"], where="post", label="adapted (x10)")
    axes[1].legend(fontsize=8)
    axes[1].set_xlabel("time (s)")
    for ax in axes:
        for t in (1.0, 4.0, 7.0):
            ax.axvline(t, color="k", linewidth=0.6)
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 17: impulse (locked), release hanging still (4 s), impulse (7 s)")
    return save_figure(fig, out, "fig17_disturbance.png")


def fig18_drop_and_slew(out: Path) -> tuple[str, dict[str, float]]:
    """Fig. 18: the pendulum let go at 1 s as a 60 cm slew begins (systems/paper_a/adaptive_drop_slew.ssd,
    seed 0), and what it measures: the hub's sweep, the adaptation, the payload at the end."""
    from ..api import run_system

    plt = pyplot()
    r = run_system(
        SYSTEMS / "adaptive_drop_slew.ssd",
        seed=0,
        outputs=[
            "arm.pendulum_angle",
            "arm.payload_position",
            "arm.hub_angle",
            "supervisor.adapted",
            "supervisor.pendulum_length_estimate",
            "scenario.signal_1",
        ],
    )
    t, adapted = r.time, r["supervisor.adapted"] > 0
    hub = np.degrees(r["arm.hub_angle"])
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 8))
    axes[0].plot(t, np.degrees(r["arm.pendulum_angle"]))
    axes[0].axhspan(-5, 5, color="grey", alpha=0.2)
    axes[0].set_ylabel("pendulum (deg)")
    axes[1].plot(t, 100 * r["arm.payload_position"], label="payload (cm)")
    axes[1].plot(t, 100 * r["scenario.signal_1"], "--", label="commanded (cm)")
    axes[1].legend(fontsize=8)
    axes[2].plot(t, hub, label="hub angle (deg)")
    axes[2].step(t, 10 * adapted, where="post", label="adapted (x10)")
    axes[2].legend(fontsize=8)
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.axvline(1.0, color="k", linewidth=0.6)
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 18: drop and slew (pendulum let go at 1 s as the 60 cm slew begins)")
    name = save_figure(fig, out, "fig18_drop_and_slew.png")
    t_adapt = float(t[np.argmax(adapted)]) if adapted.any() else math.inf
    return name, {
        "hub_sweep_deg": float(np.max(hub) - np.min(hub)),
        "slew_cm": float(100 * np.ptp(r["scenario.signal_1"])),
        "adaptation_time": t_adapt,
        "identified_hz": hz_of(float(r["supervisor.pendulum_length_estimate"][-1])),
        "pendulum_within_5_deg_s": float(t[np.abs(np.degrees(r["arm.pendulum_angle"])) > 5][-1]),
        "payload_error_end_mm": float(1000 * abs(r["arm.payload_position"][-1] - r["scenario.signal_1"][-1])),
    }


# issue 15's "Done when" (paper A, Fig. 16): at most, over every seed of every pendulum from 1.5 to 2.5 Hz
# The decided targets (docs/paper_a.md, "Targets"), each over every seed of every pendulum from 1.5 to
# 2.5 Hz (FREQUENCIES and BETWEEN_HZ). ESPRIT and the supervisor are the paper's method, held to 1.5x
# the paper's 1.8 s; the filter bank, our identifier beyond the paper, finds the let-go itself.
ADAPTATION_TARGETS = {
    "ESPRIT and the supervisor": {"adaptation_delay": 2.7, "frequency_error_percent": 6.0},
    "filter bank": {"adaptation_delay": 1.5, "frequency_error_percent": 3.0},
}
MEDIAN_RUN_TARGETS = {"payload_after_swap_mm": 2.0, "pendulum_after_swap_deg": 5.0}  # both identifiers
FILTER_BANK_WORST_RUN = {"payload_after_swap_mm": 2.5, "pendulum_after_swap_deg": 6.0}
SWAP_THROW_MM = 15.0  # the payload in the AFTER_SWAP s after the swap, every run
READAPTATION_ERROR_PERCENT = 3.0


_UNITS = {
    "adaptation_delay": "s",
    "frequency_error_percent": "%",
    "payload_after_swap_mm": "mm",
    "pendulum_after_swap_deg": "deg",
    "payload_swap_throw_mm": "mm",
}


def target_lines(data: dict[str, Any]) -> list[str]:
    """The report's first table: each decided target against ESPRIT and the supervisor and against
    the filter bank as it ships (let-go detected), the told filter bank beside them."""
    fb = data["filter_bank"]
    columns = {
        "ESPRIT and the supervisor": [*data["frequencies"].values(), *data["between"].values()],
        "filter bank, let-go detected (as shipped)": [*fb["drop"].values(), *fb["between"].values()],
        "filter bank, told of the let-go": [*fb["told"].values(), *fb["told_between"].values()],
    }
    return [
        "## Against the targets",
        "",
        f"Over {fb['seeds']} seeds of each of {Pendulums(**data['pendulums']).all_of_them()}. "
        "ESPRIT and the supervisor are the paper's "
        "method, held to 1.5 times the paper's 1.8 s; the filter bank is our identifier beyond the paper, and "
        "its targets hold as it ships, finding the let-go in the data; told of the let-go, it is shown beside. "
        "The sensor noise (1 mm, 5 mrad, 2 mrad/s) is ours: the paper gives none.",
        "",
        "| target | " + " | ".join(columns) + " |",
        "|---|" + "---|" * len(columns),
        *_measured_rows(columns),
        *_readaptation_rows(data),
        "",
        "The noise floor under these targets: with the right design from the start and no swap, the largest "
        f"|payload| from the release + {2 + AFTER_SWAP:g} s is "
        f"{max(r['payload_after_swap_mm']['worst'] for r in data['reference'].values()):.2f} mm in the worst "
        f"seed (the payload table), and the sensor noise keeps the 2.5 Hz pendulum swinging at "
        f"{pendulum_noise_deg(2.5):.2f} deg RMS (its design's closed loop, ClosedLoop.pendulum_noise_rms; "
        "`report paper-a-lqg` has the trade-off).",
        "",
    ]


def _measured_rows(columns: dict[str, list[dict[str, Any]]]) -> list[str]:
    """The targets' rows of the drops' metrics: each column's worst (or median) run, judged or
    (no bound: None) reported."""

    def row(label: str, name: str, stat: str, bounds: list[float | None]) -> str:
        cells = []
        for stats, bound in zip(columns.values(), bounds):
            value = max(s[name][stat] for s in stats)
            shown = f"{value:.2f} {_UNITS[name]}"
            cells.append(shown if bound is None else f"{shown}: {'met' if value <= bound else 'missed'}")
        return f"| {label} | " + " | ".join(cells) + " |"

    own = [ADAPTATION_TARGETS["ESPRIT and the supervisor"], *[ADAPTATION_TARGETS["filter bank"]] * 2]
    after = f"from the swap + {AFTER_SWAP:g} s"
    rows = [
        row(f"{label}: at most {' / '.join(f'{b[name]:g}' for b in own[:2])} {_UNITS[name]}", name, "worst",
            [b[name] for b in own])
        for name, label in (("adaptation_delay", "adaptation after the release, every run"),
                            ("frequency_error_percent", "identified frequency off by, every run"))
    ]  # fmt: skip
    for name, bound in MEDIAN_RUN_TARGETS.items():
        word = "payload" if name.startswith("payload") else "pendulum"
        rows.append(
            row(f"{word} {after}, the median run: at most {bound:g} {_UNITS[name]}", name, "median", [bound] * 3)
        )
    for name, bound in FILTER_BANK_WORST_RUN.items():
        word = "payload" if name.startswith("payload") else "pendulum"
        label = f"{word} {after}, the worst run: at most {bound:g} {_UNITS[name]} (the filter bank; ESPRIT's reported)"
        rows.append(row(label, name, "worst", [None, bound, bound]))
    label = f"payload in the {AFTER_SWAP:g} s after the swap, every run: at most {SWAP_THROW_MM:g} mm"
    return [*rows, row(label, "payload_swap_throw_mm", "worst", [SWAP_THROW_MM] * 3)]


def _readaptation_rows(data: dict[str, Any]) -> list[str]:
    """The targets' rows of identification again (after a re-lock, after a length change while
    held) and of false adaptations."""
    fb, relock = data["filter_bank"], data["relock"]

    def again(s: dict, judged: bool = True) -> str:
        """The worst delay and error of an identification again; judged against the filter bank's
        target, or (ESPRIT's, for which none is decided) reported."""
        delay, error = s["readaptation_delay"]["worst"], s["readapted_error_percent"]["worst"]
        if not math.isfinite(delay):
            return "not in every seed" + (": missed" if judged else "")
        shown = f"{delay:.2f} s after the let-go, {error:.1f} % off"
        return f"{shown}: {'met' if error <= READAPTATION_ERROR_PERCENT else 'missed'}" if judged else shown

    dist = data["disturbance"]
    second = sum(1 for s in data["frequencies"].values() if s["readaptations"]["worst"] > 0)
    false = [
        (
            dist["false_adaptations"] + second,
            f"{dist['false_adaptations']} in {dist['runs']} disturbance runs, a "
            f"second adaptation at {second} of {len(data['frequencies'])} pendulums",
        ),
        (
            fb["disturbance"]["false"]["worst"],
            f"{'none' if fb['disturbance']['false']['worst'] == 0 else 'some'} before the push, {fb['seeds']} runs",
        ),
        (
            fb["told_disturbance"]["adapted"],
            f"{fb['told_disturbance']['adapted']} in {fb['told_disturbance']['runs']} disturbance runs",
        ),
    ]
    return [
        f"| identified again after re-locking, every seed, within {READAPTATION_ERROR_PERCENT:g} % (the filter bank; "
        f"ESPRIT's reported; worst delay, error) | {again(relock['told'], False)} | {again(relock['filter bank'])} | "
        f"{again(relock['filter bank, told'])} |",
        f"| identified again after a length change while held, the same | {again(data['readaptation'], False)} | "
        f"{again(relock[f'filter bank, {SECOND_HZ:g} Hz let go'])} | "
        f"{again(relock[f'filter bank, told, {SECOND_HZ:g} Hz let go'])} |",
        "| false adaptations: none | " + " | ".join(f"{t}: {'met' if n == 0 else 'missed'}" for n, t in false) + " |",
    ]


def pendulum_noise_deg(hz: float) -> float:
    """RMS pendulum angle (deg) that the sensor noise leaves under the dynamic design of `hz`, on its plant."""
    from ..control.lqg import closed_loop, design

    d = design(length_of(hz))
    return math.degrees(float(np.linalg.norm(closed_loop(d, length_of(hz)).pendulum_noise_rms(d, SENSOR_NOISE))))


def markdown(
    data: dict[str, Any], table: list, quiet: dict, reference: dict, noise_free: dict, seeds: int, figures: list[str]
) -> str:
    # long: the report's prose, a paragraph per f-string in the order it reads; its figures come computed
    """report.md from the tables' data and the figures' names."""

    def cell(s: dict, scale: float = 1.0, unit: str = "s") -> str:
        return f"{s['median'] * scale:.2f} {unit} (worst {s['worst'] * scale:.2f})"

    def percent(s: dict) -> str:
        return f"{s['median']:+.1f} % (worst {s['worst']:.1f})"

    def after_swap(s: dict) -> str:
        """adaptation | frequency error | within 5 deg after the swap | payload from the swap + AFTER_SWAP"""
        return (
            f"{cell(s['adaptation_delay'])} | {percent(s['frequency_error_percent'])} | "
            f"{cell(s['within_5_deg_after_swap'])} | {cell(s['payload_after_swap_mm'], unit='mm')}"
        )

    md = [
        "# Paper A rebuilt: the self-tuning regulator",
        "",
        f"adaptive_drop over pendulum frequencies (sqrt(g/l)) x {seeds} noise seeds, {STOP:g} s each; "
        f"adaptive_disturbance over {seeds} seeds. Median (worst over seeds). Targets: adaptation at most 1.5 s "
        "after the release, identified frequency within 3 %, pendulum within 5 deg and payload within 2 mm from "
        f"the swap + {AFTER_SWAP:g} s (paper A, Fig. 16), no false adaptation. Sensor noise: vision 1 mm and 5 mrad "
        "at 60 Hz, 30 ms late; hub rate 2 mrad/s (systems/paper_a/*.ssv).",
        "",
        *target_lines(data),
        "## Identification and the pendulum",
        "",
        "| pendulum | runs | detection | adaptation | frequency error | pendulum within 5 deg, after the swap | "
        f"largest pendulum angle from swap + {AFTER_SWAP:g} s |",
        "|---|---|---|---|---|---|---|",
    ]
    for f, s, n in table:
        md.append(
            f"| {f:.2f} Hz | {n} | {cell(s['detection_delay'])} | {cell(s['adaptation_delay'])} | "
            f"{percent(s['frequency_error_percent'])} | {cell(s['within_5_deg_after_swap'])} | "
            f"{cell(s['pendulum_after_swap_deg'], unit='deg')} |"
        )
    md += [
        "",
        f"Between those pendulums ({seeds} seeds each):",
        "",
        "| pendulum | adaptation | frequency error | pendulum within 5 deg, after the swap | "
        f"payload from swap + {AFTER_SWAP:g} s | largest pendulum angle from swap + {AFTER_SWAP:g} s |",
        "|---|---|---|---|---|---|",
    ]
    for f, s in data["between"].items():
        md.append(f"| {f:.3f} Hz | {after_swap(s)} | {cell(s['pendulum_after_swap_deg'], unit='deg')} |")
    md += [
        "",
        "## The payload",
        "",
        f"Largest |payload position| from the swap + {AFTER_SWAP:g} s to the end, with and without sensor noise; "
        "the same for the dynamic design of the true pendulum known from the start (pendulum_release, released "
        f"at the same time, same seeds; from the release + {2 + AFTER_SWAP:g} s, where the adaptive runs' swap + "
        f"{AFTER_SWAP:g} s lies); and the largest in the run's last 2 s.",
        "",
        f"| pendulum | from swap + {AFTER_SWAP:g} s | the same, no sensor noise | right design from the start | "
        "last 2 s | right design: last 2 s | right design, no sensor noise: last 2 s |",
        "|---|---|---|---|---|---|---|",
    ]
    for f, s, _n in table:
        ref, q = reference[f], quiet[f]
        md.append(
            f"| {f:.2f} Hz | {cell(s['payload_after_swap_mm'], unit='mm')} | "
            f"{q['payload_after_swap_mm']['median']:.2f} mm | {cell(ref['payload_after_swap_mm'], unit='mm')} | "
            f"{cell(s['payload_error_mm'], unit='mm')} | {cell(ref['payload_error_mm'], unit='mm')} | "
            f"{noise_free[f]['payload_error_mm']['median']:.2f} mm |"
        )
    off = data["off_model"]
    md += [
        "",
        "## A plant off the design model",
        "",
        "The designs, the eq. 13 table and the swing correction all come from the fitted arm. Here the plant's arm "
        f"differs from it by a few per cent ({data['off_model_seeds']} seeds each, same sensor noise):",
        "",
        "| plant | pendulum | adaptation | frequency error | pendulum within 5 deg, after the swap | "
        f"payload from swap + {AFTER_SWAP:g} s |",
        "|---|---|---|---|---|---|",
    ]
    for name, by_hz in off.items():
        for f, s in by_hz.items():
            md.append(f"| {name} | {f:.2f} Hz | {after_swap(s)} |")
    readapted = sum(1 for _, s, _ in table if s["readaptations"]["worst"] > 0)
    md += [
        "",
        f"Disturbance test: {data['disturbance']['false_adaptations']} false adaptations in "
        f"{data['disturbance']['runs']} runs. The supervisor keeps identifying after it adapts (below); in the "
        f"{sum(n for _, _, n in table)} drop runs, pendulums with a second, false adaptation in any seed: "
        f"{readapted} of {len(table)}.",
        "",
        "Detection and adaptation delays are after the release; 'within 5 deg' is the last time the pendulum is "
        "outside 5 deg, after the swap. A 45 deg swing runs slower than the linear closed loop, by c theta^2 with c "
        "measured on the nonlinear models (flexfmu/models/swing_calibration.py); the supervisor corrects for it "
        "from the mode's amplitude. Where the noise-free column is small and the right design from the start "
        "does no better, the payload error is the sensor noise's, not the swap's.",
        "",
    ]
    ra = data["readaptation"]
    md += [
        "## Re-adaptation: the pendulum caught, lengthened and let go again",
        "",
        f"systems/paper_a/adaptive_length_change.ssd ({data['readaptation_seeds']} seeds): 2.0 Hz dropped at "
        f"{RELEASE:g} s, caught at {CATCH:g} s, lengthened to {SECOND_HZ:g} Hz while held, dropped again at "
        f"{SECOND_DROP:g} s. The supervisor keeps identifying under the dynamic design (its table of the running "
        "design's roots on other pendulums) and counts only detections that move the payload by 2 mm or more and "
        "are damped at most 2 %.",
        "",
        "| adaptations | at the catch (false) | second adaptation, after the second drop | its frequency error | "
        "pendulum within 5 deg, after the second drop |",
        "|---|---|---|---|---|",
        f"| {ra['adaptations']['median']:.0f} (worst {ra['adaptations']['worst']:.0f}) | "
        f"{ra['at_the_catch']['worst']:.0f} | {cell(ra['readaptation_delay'])} | "
        f"{percent(ra['readapted_error_percent'])} | "
        f"{cell(ra['within_5_deg_after_second_drop'])} |",
        "",
        "A pendulum caught again is not detected: under the dynamic design the locked plant leaves no lightly "
        "damped pole in the region (the design's pendulum estimate rings at 12-20 % damping), so the design for "
        "the pendulum stays in place; it holds the locked plant stable.",
        "",
    ]
    rl, untold = data["relock"]["told"], data["relock"]["not told"]
    md += [
        "## Re-locking: the pendulum caught and let go again",
        "",
        f"systems/paper_a/adaptive_relock.ssd ({data['readaptation_seeds']} seeds): 2.0 Hz dropped at {RELEASE:g} s, "
        f"caught at {CATCH:g} s and held, let go at {LET_GO:g} s. A held pendulum cannot be identified (above), so "
        "the supervisor is told of the catch: its `pendulum_lock` input is wired to the signal that holds the "
        "pendulum. It brings back the rigid design while the pendulum is held and identifies it afresh, through "
        "the rigid design's table, once it is let go. 'Not told': the same catch in adaptive_length_change, whose "
        "supervisor keeps the dynamic design.",
        "",
        "| supervisor | adaptations | rigid design after the catch | false, while held | adaptation after the "
        "let-go | its frequency error | payload while held | payload after the let-go |",
        "|---|---|---|---|---|---|---|---|",
        f"| told | {rl['adaptations']['median']:.0f} (worst {rl['adaptations']['worst']:.0f}) | "
        f"{cell(rl['rigid_after_catch'])} | {rl['false_while_held']['worst']:.0f} | "
        f"{cell(rl['readaptation_delay'])} | {percent(rl['readapted_error_percent'])} | "
        f"{cell(rl['payload_while_held_mm'], unit='mm')} | {cell(rl['payload_after_let_go_mm'], unit='mm')} |",
        f"| not told | {untold['adaptations']['median']:.0f} (worst {untold['adaptations']['worst']:.0f}) | - | "
        f"{untold['false_while_held']['worst']:.0f} | - | - | {cell(untold['payload_while_held_mm'], unit='mm')} | "
        f"{cell(untold['payload_after_let_go_mm'], unit='mm')} |",
        *[
            f"| {name} | {r['adaptations']['median']:.0f} (worst {r['adaptations']['worst']:.0f}) | "
            f"{cell(r['rigid_after_catch'])} | {r['false_while_held']['worst']:.0f} | "
            f"{cell(r['readaptation_delay'])} | {percent(r['readapted_error_percent'])} | "
            f"{cell(r['payload_while_held_mm'], unit='mm')} | {cell(r['payload_after_let_go_mm'], unit='mm')} |"
            for name, r in data["relock"].items()
            if name.startswith("filter bank")
        ],
        "",
        "The filter bank rows: the same catch on adaptive_drop_filter_bank.ssd, as it ships (the first let-go "
        "found in the data) and told of the let-go: the pendulum let go at "
        f"{LET_GO:g} s as it was, or lengthened to {SECOND_HZ:g} Hz while held and let go at {SECOND_DROP:g} s "
        "(adaptive_length_change's scenario). Either way its supervisor is told of the catch, and so of the "
        "gripper's letting go again: it identifies from that sample, 1.3 s before it adapts.",
        "",
        "The payload columns are the largest |payload position| while held and from the let-go to the end. The "
        "switch's decaying torque difference (controller.bump_time_constant) is an impulse on the free rigid body, "
        "which the rigid design's soft position loop lets drift: it is 0.1 s for that reason "
        "(flexfmu/models/lqg_controller.py).",
        "",
    ]
    fb = data["filter_bank"]
    md += [
        "## The filter bank in ESPRIT's place",
        "",
        "systems/paper_a/adaptive_drop_filter_bank.ssd: the same drop, with ESPRIT and the supervisor replaced by "
        "the FilterBankSupervisor (flexfmu/control/filter_bank.py). As it ships it finds the let-go in the data "
        "(`supervisor.let_go = detected`): a CUSUM of a locked-arm Kalman filter's innovations alarms, and from "
        "3 samples before the alarm it runs 65 Kalman filters, one per pendulum from 1.2 to 2.8 Hz, on the "
        "measured outputs and the commanded hub torque, with every state unknown at the start; 1.3 s later the "
        "least prediction error gives the swing's frequency, corrected for its amplitude as above. Told of the "
        "let-go (`supervisor.let_go = told`, the release signal), it starts at the release itself, and adapts "
        f"1.3 s after it by construction. {fb['seeds']} seeds for the {len(fb['drop'])} pendulums and those between; "
        f"{fb['few']} for the off-model plants and the slew.",
        "",
        "| case | pendulum | adaptation | frequency error | pendulum within 5 deg, after the swap | "
        f"payload from swap + {AFTER_SWAP:g} s | largest pendulum angle from swap + {AFTER_SWAP:g} s |",
        "|---|---|---|---|---|---|---|",
    ]
    rows = (
        [("drop", f, st) for f, st in fb["drop"].items()]
        + [("between", f, st) for f, st in fb["between"].items()]
        + [(name, f, st) for name, by_hz in fb["off_model"].items() for f, st in by_hz.items()]
        + [("told: drop", f, st) for f, st in fb["told"].items()]
        + [("told: between", f, st) for f, st in fb["told_between"].items()]
    )
    for case, f, st in rows:
        md.append(f"| {case} | {f:.3f} Hz | {after_swap(st)} | {cell(st['pendulum_after_swap_deg'], unit='deg')} |")
    filter_bank_noise_free = ", ".join(
        f"{q['payload_after_swap_mm']['median']:.2f} mm at {f:g} Hz" for f, q in fb["drop_noise_free"].items()
    )
    md += [
        "",
        f"Without sensor noise the payload from the swap + {AFTER_SWAP:g} s is {filter_bank_noise_free}: the swap comes "
        "earlier than ESPRIT's, on a swing as large, and the dynamic design's damping of it has not quite "
        f"settled {AFTER_SWAP:g} s later; the sensor noise adds the rest.",
    ]
    handover = {
        "carried over (the default)": {"noisy": fb["drop"], "noise_free": fb["drop_noise_free"]},
        **fb["handover"],
    }
    md += [
        "",
        "The swap's transient against the estimate the new design starts from (flexfmu/models/lqg_controller.py): "
        "carried over coordinate by coordinate, the pendulum at zero; or handed over, the new design's estimator "
        "run over the last 0.5 s as a time-varying Kalman filter, the pendulum unknown at its start "
        f"(`handover_time`), its pendulum feedback optionally rising from zero (`handover_ramp`). {fb['seeds']} "
        f"seeds; each cell the worst of the {len(fb['drop'])} pendulums (for 'within 5 deg' the largest median) "
        "and which.",
        "",
        f"| estimate at the swap | payload from swap + {AFTER_SWAP:g} s | the same, no sensor noise | payload in the "
        f"{AFTER_SWAP:g} s after the swap | the same, no sensor noise | pendulum within 5 deg, after the swap | "
        f"largest pendulum angle from swap + {AFTER_SWAP:g} s |",
        "|---|---|---|---|---|---|---|",
    ]

    def worst(by_hz: dict, name: str, unit: str, stat: str = "worst") -> str:
        """The largest `stat` over the pendulums, and which one."""
        f = max(by_hz, key=lambda f: by_hz[f][name][stat])
        return f"{by_hz[f][name][stat]:.2f} {unit} ({f:g} Hz)"

    for label, h in handover.items():
        noisy, quiet_runs = h["noisy"], h["noise_free"]
        md.append(
            f"| {label} | {worst(noisy, 'payload_after_swap_mm', 'mm')} | "
            f"{worst(quiet_runs, 'payload_after_swap_mm', 'mm')} | {worst(noisy, 'payload_swap_throw_mm', 'mm')} | "
            f"{worst(quiet_runs, 'payload_swap_throw_mm', 'mm')} | "
            f"{worst(noisy, 'within_5_deg_after_swap', 's', 'median')} | "
            f"{worst(noisy, 'pendulum_after_swap_deg', 'deg')} |"
        )
    sl = fb["slew"]
    md += [
        "",
        f"Fig. 18's drop during the 60 cm slew ({SLEW_HZ:g} Hz let go at {SLEW_RELEASE:g} s, {fb['few']} seeds): "
        f"adapted {cell(sl['adaptation_delay'])} after the let-go, {percent(sl['frequency_error_percent'])} off; "
        f"pendulum within 5 deg {cell(sl['within_5_deg_after_swap'])} after the swap; payload "
        f"{cell(sl['payload_error_end_mm'], unit='mm')} from the command at the end.",
    ]
    dd, td = fb["disturbance"], fb["told_disturbance"]
    esprit_push = data["disturbance"]["after_the_push"]
    md += [
        "",
        f"Disturbance test on the same system ({fb['seeds']} seeds; the pendulum locked until it is let go "
        f"hanging still at 4 s, an impulse on the pad at {IMPULSE:g} s): {'no' if dd['false']['worst'] == 0 else 'a'} "
        f"false adaptation before the push; the push sets the free pendulum swinging, a let-go it finds: adapted "
        f"{cell(dd['delay'])} after the push, {percent(dd['error_percent'])} off. ESPRIT's supervisor on the same "
        f"test: {cell(esprit_push['delay'])} after the push, {percent(esprit_push['error_percent'])} off. Told of "
        f"the let-go, it adapted in {td['adapted']} of {td['runs']}: at the let-go the locked arm explains the "
        "samples as well as any free pendulum, and a push is no let-go it is told of.",
        "",
    ]
    slew = data["drop_and_slew"]
    md += [
        "## Fig. 18: drop and slew",
        "",
        f"The slew commands {slew['slew_cm']:.0f} cm; the hub sweeps {slew['hub_sweep_deg']:.1f} deg (the paper: "
        f"more than 40 deg). Adapted at {slew['adaptation_time']:.2f} s to {slew['identified_hz']:.2f} Hz "
        f"(true 2.00 Hz); pendulum within 5 deg from {slew['pendulum_within_5_deg_s']:.2f} s; payload "
        f"{slew['payload_error_end_mm']:.2f} mm from the command at the end. 60 cm at the pad of a 1.2 m arm is "
        "28.6 deg of rigid rotation: more than 40 deg needs an arm of at most 0.86 m, or a hub that leads the pad "
        "by 11 deg and more.",
        "",
        *[f"![{f}]({f})" for f in figures],
        "",
    ]
    return "\n".join(md)


def report(out: Path, seeds: int = 10, workers: int | None = None, pendulums: Pendulums | None = None) -> Path:
    """The paper A self-tuning regulator report: the sweeps, each table and figure, then report.md
    and paper_a_adaptive.json; over every pendulum of Pendulums unless `pendulums` chooses fewer."""
    from ..packaging.builder import build_fmus

    p = pendulums or Pendulums()
    out.mkdir(parents=True, exist_ok=True)
    build_fmus()
    drops, quiet_drops, dist = drop_and_disturbance_runs(out, seeds, workers, p.frequencies)
    reference = reference_runs(out, seeds, workers, frequencies=p.frequencies)
    noise_free = reference_runs(out, seeds, workers, noise=False, frequencies=p.frequencies)
    table = drop_table(drops, p.frequencies)
    quiet = {f: stats for f, stats, _ in drop_table(quiet_drops, p.frequencies)}
    false = [r["metrics"]["push_false"] for r in dist.rows if r["status"] == "ok"]  # adapted before the push
    push = _stats(
        [
            {"metrics": {n: r["metrics"][f"push_{n}"] for n in ImpulseMetric.names}}
            for r in dist.rows
            if r["status"] == "ok"
        ],
        ImpulseMetric.names,
    )
    fig18, slew = fig18_drop_and_slew(out)
    off_seeds = min(seeds, 3)
    off = off_model_runs(out, off_seeds, workers, p.off_model)
    between = between_runs(out, seeds, workers, p.between)  # the targets hold for every pendulum, over as many seeds
    readapt = readaptation_runs(out, seeds, workers)
    relock = relock_runs(out, seeds, workers)
    filter_bank = filter_bank_runs(out, seeds, off_seeds, workers, p)
    data = {
        "pendulums": {name: getattr(p, name) for name in ("frequencies", "between", "off_model", "example")},
        "frequencies": {str(f): stats for f, stats, _ in table},
        "noise_free": {str(f): v for f, v in quiet.items()},
        "disturbance": {"runs": len(false), "false_adaptations": int(sum(false)), "after_the_push": push},
        "reference": {str(f): v for f, v in reference.items()},
        "reference_noise_free": {str(f): v for f, v in noise_free.items()},
        "drop_and_slew": slew,
        "off_model": off,
        "off_model_seeds": off_seeds,
        "between": between,
        "readaptation": readapt,
        "readaptation_seeds": seeds,
        "relock": relock,
        "filter_bank": filter_bank,
    }
    figures = [
        fig16_drop(out, drops, p.example),
        fig15_singular_values(out, drops, p.example),
        fig17_disturbance(out, dist),
        fig18,
    ]
    (out / "report.md").write_text(markdown(data, table, quiet, reference, noise_free, seeds, figures))
    (out / "paper_a_adaptive.json").write_text(json.dumps(data, indent=1, default=float))
    return out / "report.md"
