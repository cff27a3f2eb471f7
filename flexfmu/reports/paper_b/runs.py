"""The report's sweeps: their plans and their runs."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from .cases import (
    AT_REST,
    BANDS,
    CUTOFFS,
    ENCODERS,
    EXPERIMENTS,
    HIT_TIME,
    IDEAL_LINES,
    IDENTIFIERS,
    LONG_HIT,
    MASSES,
    NOISE_LEVELS,
    OUTPUTS,
    PAPER_TEST,
    SPANS,
    SYSTEMS,
)
from .metrics import metrics


def _grid(extra: dict[str, list], noise: list[float] | None = None, masses: Sequence[float] = MASSES) -> dict:
    """A sweep's grid: every mass (or `masses`), the default noise (or `noise`), and `extra`."""
    return {
        "arm.tip_mass": masses,
        "strain_gauge.noise_std": [NOISE_LEVELS["default"]] if noise is None else noise,
        **extra,
    }


def _plans(seeds: int, levels: tuple[str, ...], cutoff_seeds: int) -> list[tuple[str, int, dict, int]]:
    """The report's sweeps, in the order the report reads them: (name, experiment, grid, seeds)."""
    plans = []
    for e in EXPERIMENTS:
        # type 3: the identifiers start at the hit (experiment3.ssd binds identify_from), the run lasts the horizon after it
        every_level = [NOISE_LEVELS[lv] for lv in levels]
        plans += [
            (f"experiment{e}", e, _grid({"encoder.counts_per_pulse": [ENCODERS["4096"]]}, every_level), seeds),
            (f"experiment{e}_1024", e, _grid({"encoder.counts_per_pulse": [ENCODERS["1024"]]}), seeds),
            (f"experiment{e}_span1", e, _grid({"least_squares.difference_span": [1]}), seeds),
        ]
        if e != 3:  # what the encoder's counts cost: the same runs without quantization
            plans.append((f"experiment{e}_ideal", e, _grid({"encoder.pulses_per_revolution": [IDEAL_LINES]}), seeds))
    spans = {"least_squares.difference_span": list(SPANS)}
    cutoffs = {"filtered_least_squares.cutoff_frequency": [c for c in CUTOFFS if c != 10.0]}
    plans += [
        ("experiment3_at_rest", 3, _grid(AT_REST), seeds),
        ("experiment1_paper_test", 1, _grid({k: [v] for k, v in PAPER_TEST.items()}), seeds),
        *[(f"experiment{e}_spans", e, _grid(spans), cutoff_seeds) for e in EXPERIMENTS],
        ("experiment3_long_hit", 3, _grid({"trajectory.hit_duration": [LONG_HIT]}), seeds),
        ("cutoff", 1, _grid(cutoffs, masses=[2.930]), cutoff_seeds),
    ]
    return plans


def run_sweeps(
    out: Path, seeds: int, workers: int, levels: tuple[str, ...], horizon: float, cutoff_seeds: int
) -> list[dict]:
    """The report's runs, through flexfmu.sweep (resumable: a second report reuses finished runs)."""
    from ...sweeps import sweep

    plans = _plans(seeds, levels, cutoff_seeds)
    level_of = {v: k for k, v in NOISE_LEVELS.items()}
    encoder_of = {v: k for k, v in ENCODERS.items()}

    def encoder(p: dict) -> str:
        if p.get("encoder.pulses_per_revolution", 1024) == IDEAL_LINES:
            return "ideal"
        return encoder_of[p.get("encoder.counts_per_pulse", ENCODERS["4096"])]

    results = []
    for name, e, grid, n in plans:
        print(f"  {name}: {math.prod(len(v) for v in grid.values()) * n} runs")
        from_hit = e == 3 and grid.get("algebraic.identify_from") != [0.0]
        stop = horizon + (HIT_TIME if from_hit else 0.0)
        sw = sweep(
            SYSTEMS / f"experiment{e}.ssd",
            grid,
            n,
            out=out / "runs" / name,
            metrics=metrics(e),
            stop_time=stop,
            outputs=OUTPUTS,
            workers=workers,
        )
        for row in sw.rows:
            p, m = row["parameters"], row["metrics"]
            case = {
                "experiment": e,
                "mass": p["arm.tip_mass"],
                "seed": row["seed"],
                "noise": level_of[p["strain_gauge.noise_std"]],
                "encoder": encoder(p),
                "cutoff": p.get("filtered_least_squares.cutoff_frequency", 10.0),
                "run": row["run"],
                "from_hit": from_hit,
                "span": p.get("least_squares.difference_span", 20),
                "hit": p.get("trajectory.hit_duration", 0.01),
                "test": "paper" if p.get("algebraic.window") == PAPER_TEST["algebraic.window"] else "ours",
                "store": str(sw.out / "runs" / f"{row['run']}.npz"),
            }
            if row["status"] != "ok":
                results.append({"case": case, "error": row["error"]})
                continue
            results.append(
                {
                    "case": case,
                    "times": {i: [m[f"{i}:{int(100 * b)}"] for b in BANDS] for i in IDENTIFIERS},
                    "reset": {"time": m["reset:time"], "error_percent": m["reset:error_percent"]},
                }
            )
    return results
