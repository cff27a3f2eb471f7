"""`report`: every sweep, table and figure, then report.md and paper_b.json."""

from __future__ import annotations

import json
import os
from pathlib import Path

from .cases import HORIZON, LONG_HIT, NOISE_LEVELS, PAPER_TABLE2, PAPER_TABLE4, SPANS
from .figures import fig3_signals, fig7_cutoff, fig7_cutoff_sweep, figs8_10_estimates
from .markdown import markdown
from .runs import run_sweeps
from .summary import _json_safe, summarise, targets, unreproduced


def report(
    out: Path,
    seeds: int = 20,
    workers: int | None = None,
    levels: tuple[str, ...] = tuple(NOISE_LEVELS),
    horizon: float = HORIZON,
    cutoff_seeds: int = 5,
) -> Path:
    """Run everything and write report.md, the figures and paper_b.json into `out`: the sweeps, then
    each table and figure (summarise, targets, figs8_10_estimates, fig7_cutoff_sweep, fig7_cutoff)."""
    from ...packaging.builder import build_fmus

    out.mkdir(parents=True, exist_ok=True)
    build_fmus()  # once, before the workers start
    workers = workers or os.cpu_count() or 1
    results = run_sweeps(out, seeds, workers, levels, horizon, cutoff_seeds)
    errors = [r for r in results if "error" in r]
    summaries = {level: summarise(results, level) for level in levels}
    summaries["default/1024"] = summarise(results, "default", "1024")
    summaries["default/at_rest"] = summarise(results, "default", "4096", at_rest=True)
    summaries["default/span1"] = summarise(results, "default", "4096", span=1)
    summaries["default/ideal"] = summarise(results, "default", "ideal")
    summaries["default/paper_test"] = summarise(results, "default", "4096", test="paper")
    summaries["default/long_hit"] = summarise(results, "default", "4096", hit=LONG_HIT)
    for n in SPANS:
        summaries[f"default/span{n}"] = summarise(results, "default", "4096", span=n)
    main = summaries["default"] if "default" in summaries else summaries[levels[0]]
    sweep = fig7_cutoff_sweep(results)
    refs = {
        "least squares": main["convergence"]["least_squares"]["1/2.93"],
        "algebraic": main["convergence"]["algebraic"]["1/2.93"],
    }
    figures = [fig3_signals(out)] + figs8_10_estimates(results, out) + [fig7_cutoff(sweep, refs, out)]
    goal = targets(main)
    (out / "report.md").write_text(markdown(results, errors, summaries, main, goal, figures, seeds, horizon, levels))
    (out / "paper_b.json").write_text(
        json.dumps(
            _json_safe(
                {
                    "summaries": summaries,
                    "targets": goal,
                    "unreproduced": {
                        i: unreproduced(main, summaries, i, t)
                        for i, t in (("algebraic", PAPER_TABLE2), ("least_squares", PAPER_TABLE4))
                    },
                    "cutoff_sweep": sweep,
                    "errors": errors,
                    "runs": results,
                }
            ),
            indent=1,
        )
    )
    return out / "report.md"
