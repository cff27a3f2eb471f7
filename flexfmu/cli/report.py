"""`flexfmu report PAPER --out DIR`: a paper's tables and figures rebuilt from co-simulation."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from .common import EXIT_BAD_INPUT, EXIT_OK, positive


def add(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("report", parents=[common], help="rebuild a paper's tables and figures from co-simulation")
    p.add_argument("paper", choices=sorted(REPORTS), help="which report")
    p.add_argument("--out", type=Path, required=True, help="directory for report.md, figures and JSON")
    p.add_argument("--seeds", type=positive, help="noise seeds per case (default 20; paper-a-adaptive 10)")
    p.add_argument("--workers", type=positive, help="worker processes (default: one per core)")
    p.add_argument(
        "--frequencies",
        help="paper-a-adaptive: pendulum frequencies (Hz), comma separated, some of 1.5,1.75,2,2.25,2.5 (default all)",
    )
    p.add_argument("--levels", help="paper-b: noise levels, comma separated (default: low,default,high)")
    p.add_argument("--horizon", type=float, default=5.0, help="paper-b: simulated seconds per run (default 5)")
    p.add_argument("--cutoff-seeds", type=int, default=5, help="paper-b: seeds per cut-off of the Fig. 7 sweep")
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    from ..master import outputs

    outputs.output_folder(args.out, "--out")
    path = REPORTS[args.paper](args)
    if path is None:
        return EXIT_BAD_INPUT
    print(f"wrote {path}")
    return EXIT_OK


def _paper_b(args: argparse.Namespace) -> Path | None:
    from ..reports.paper_b import NOISE_LEVELS, report

    levels = tuple(args.levels.split(",")) if args.levels else tuple(NOISE_LEVELS)
    unknown = [lv for lv in levels if lv not in NOISE_LEVELS]
    if unknown:
        print(
            f"error: unknown noise level {', '.join(unknown)}; give some of {', '.join(NOISE_LEVELS)}", file=sys.stderr
        )
        return None
    return report(
        args.out,
        seeds=args.seeds or 20,
        workers=args.workers,
        levels=levels,
        horizon=args.horizon,
        cutoff_seeds=args.cutoff_seeds,
    )


def _paper_a_adaptive(args: argparse.Namespace) -> Path | None:
    from ..reports.paper_a_adaptive import Pendulums, report

    pendulums = None
    if args.frequencies:
        try:
            pendulums = Pendulums.chosen([float(f) for f in args.frequencies.split(",")])
        except ValueError as e:
            print(f"error: --frequencies {args.frequencies}: {e}", file=sys.stderr)
            return None
    return report(args.out, seeds=args.seeds or 10, workers=args.workers, pendulums=pendulums)


def _adaptive_b(args: argparse.Namespace) -> Path:
    from ..reports.adaptive_b import report

    return report(args.out, seeds=args.seeds or 20, workers=args.workers)


def _paper_a_lqg(args: argparse.Namespace) -> Path:
    from ..reports.paper_a_lqg import report

    return report(args.out)


REPORTS: dict[str, Callable[[argparse.Namespace], Path | None]] = {
    "adaptive-b": _adaptive_b,
    "paper-a-adaptive": _paper_a_adaptive,
    "paper-a-lqg": _paper_a_lqg,
    "paper-b": _paper_b,
}
