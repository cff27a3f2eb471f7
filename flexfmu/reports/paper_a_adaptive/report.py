"""`report`: every sweep, table and figure, then report.md and paper_a_adaptive.json."""

from __future__ import annotations

import json
from pathlib import Path

from .cases import Pendulums
from .figures import fig15_singular_values, fig16_drop, fig17_disturbance, fig18_drop_and_slew
from .markdown import markdown
from .metrics import ImpulseMetric, _stats
from .runs import (
    between_runs,
    drop_and_disturbance_runs,
    drop_table,
    filter_bank_runs,
    off_model_runs,
    readaptation_runs,
    reference_runs,
    relock_runs,
)


def report(out: Path, seeds: int = 10, workers: int | None = None, pendulums: Pendulums | None = None) -> Path:
    """The paper A self-tuning regulator report: the sweeps, each table and figure, then report.md
    and paper_a_adaptive.json; over every pendulum of Pendulums unless `pendulums` chooses fewer."""
    from ...packaging.builder import build_fmus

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
