"""The sweeps the report runs, each a table of statistics over seeds."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ...control.roots import length_of
from .cases import (
    BETWEEN_HZ,
    FILTER_BANK_OUTPUTS,
    FREQUENCIES,
    HANDOVERS,
    LET_GO,
    NOISE_FREE,
    OFF_MODEL,
    OFF_MODEL_HZ,
    OUTPUTS,
    RELEASE,
    RELOCK_HZ,
    RELOCK_STOP,
    SECOND_DROP,
    SECOND_HZ,
    SENSORS,
    STOP,
    SYSTEMS,
    Pendulums,
    scenario_of,
)
from .metrics import DropMetric, ImpulseMetric, ReadaptMetric, ReferenceMetric, RelockMetric, SlewMetric, _stats


def readaptation_runs(out: Path, seeds: int, workers: int | None) -> dict[str, dict[str, float]]:
    """adaptive_length_change over seeds: ReadaptMetric's median and worst."""
    from ...sweeps import sweep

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


def relock_runs(out: Path, seeds: int, workers: int | None) -> dict[str, dict[str, dict[str, float]]]:
    """adaptive_relock over seeds, and the same catch in adaptive_length_change (not told): RelockMetric's
    median and worst."""
    from ...sweeps import sweep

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


def reference_runs(
    out: Path, seeds: int, workers: int | None, noise: bool = True, frequencies: tuple[float, ...] = FREQUENCIES
) -> dict[float, dict[str, dict[str, float]]]:
    """ReferenceMetric over `frequencies` x seeds: pendulum_release.ssd released at RELEASE with the
    controller fixed on the design for the true length, as long as the adaptive drop; with
    `noise` False the sensors are noise-free (and one seed is enough). One sweep, its points the
    frequencies (pendulum and design length vary together)."""
    from ...sweeps import sweep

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


def drop_and_disturbance_runs(
    out: Path, seeds: int, workers: int | None, frequencies: tuple[float, ...] = FREQUENCIES
) -> tuple[Any, Any, Any]:
    """The sweeps: adaptive_drop over `frequencies` x seeds (and once without sensor noise),
    adaptive_disturbance over seeds."""
    from ...sweeps import sweep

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
    from ...sweeps import sweep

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
    from ...sweeps import sweep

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
