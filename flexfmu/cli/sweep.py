"""`flexfmu sweep SYSTEM`: a system over a parameter grid and noise seeds, resumably."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from .common import EXIT_FAILED, EXIT_OK, SYSTEM_HELP, non_negative, positive, system_file


def add(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("sweep", parents=[common], help="run a system over a parameter grid and noise seeds, resumably")
    p.add_argument("system", type=system_file, help=SYSTEM_HELP)
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="COMPONENT.VARIABLE=V1,V2,...",
        help="values of one parameter (repeatable; the sweep runs their cartesian product)",
    )
    p.add_argument("--seeds", type=int, default=1, help="noise seeds 0..N-1 per grid point (default 1)")
    p.add_argument("--stop-time", type=float, help="stop time (s), overriding the DefaultExperiment")
    p.add_argument(
        "--metric",
        action="append",
        default=[],
        metavar="KIND:COMPONENT.VARIABLE",
        help="a column of the index: final, max, min, mean or rms of a signal (repeatable)",
    )
    p.add_argument("--out", type=Path, required=True, help="directory for index.csv and runs/")
    p.add_argument("--workers", type=positive, help="local worker processes (default: one per core)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask scheduler instead")
    p.add_argument(
        "--recycle",
        type=non_negative,
        default=50,
        metavar="N",
        help="replace each local worker process after N runs, which returns what the FMUs held (default 50; 0: never)",
    )
    p.set_defaults(func=command)


def parse_grid(items: Sequence[str]) -> dict[str, list[str]]:
    """--grid COMPONENT.VARIABLE=V1,V2,... items as a mapping."""
    from ..importer.errors import InputError, Problem

    grid = {}
    for item in items:
        key, eq, values = item.partition("=")
        if not eq or "." not in key or not values:
            raise InputError(
                Problem(
                    "command line",
                    f"--grid {item}",
                    "not of the form COMPONENT.VARIABLE=V1,V2,...",
                    "write e.g. --grid arm.tip_mass=1.15,1.69,2.93",
                )
            )
        grid[key.strip()] = [v.strip() for v in values.split(",")]
    return grid


def command(args: argparse.Namespace) -> int:
    from ..master import outputs
    from ..sweeps import parse_metric, sweep

    metrics = dict(parse_metric(m) for m in args.metric)
    outputs.output_folder(args.out, "--out")
    result = sweep(
        args.system,
        parse_grid(args.grid),
        args.seeds,
        out=args.out,
        metrics=metrics,
        stop_time=args.stop_time,
        workers=args.workers,
        scheduler=args.scheduler,
        recycle=args.recycle,
    )
    print(
        f"{len(result.rows)} runs ({result.skipped} already done, {result.ran} run, {len(result.failed)} failed); "
        f"index: {result.out / 'index.csv'}"
    )
    return EXIT_FAILED if result.failed else EXIT_OK
