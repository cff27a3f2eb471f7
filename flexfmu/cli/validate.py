"""`flexfmu validate SYSTEM`: check a system without running it, and print its step grid."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import EXIT_OK, count, load, system_arguments


def add(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("validate", parents=[common], help="check a system without running it")
    system_arguments(p)
    p.add_argument(
        "--add-connectors",
        action="store_true",
        help="first declare in the .ssd, in place, every SSP connector its connections, bindings and "
        "events use (kind, type and unit from the FMUs)",
    )
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    from ..importer import graph

    if args.add_connectors:
        _add_connectors(args)
    desc = load(args)
    for w in desc.warnings:
        print(f"warning: {w}")
    order = graph.feedthrough_order(desc.components, desc.connections)
    print(
        f"{desc.path}: system {desc.name!r} is valid: {count(len(desc.components), 'component')}, "
        f"{count(len(desc.connections), 'connection')}, {count(len(desc.events), 'event')}, "
        f"t = {desc.start_time:g} .. {desc.stop_time:g} s, base step {desc.base_step} s, {desc.algorithm}"
    )
    for name in order:
        spec = desc.components[name]
        runs = spec.info.interface
        if spec.solver is not None:
            largest = f"{spec.solver.max_step:g} s" if spec.solver.max_step else "a fiftieth of the run"
            runs += (
                f" ({spec.solver.name}, relative tolerance {spec.solver.relative_tolerance:g}, largest step {largest})"
            )
        ticks = count(desc.decimation(name), "tick")
        print(f"  {name:<20} {spec.info.model_identifier:<28} step {spec.step} s ({ticks}), {runs}")
    return EXIT_OK


def _add_connectors(args: argparse.Namespace) -> None:
    from ..api import build_missing
    from ..importer.errors import InputError, Problem
    from ..ssp.connectors import complete_file

    build_missing(args.system)
    try:
        added = complete_file(Path(args.system), step=args.step)
    except ValueError as e:
        raise InputError(Problem(args.system, "file", str(e), "give the .ssd file")) from None
    print(
        f"{args.system}: declared {added} more connectors"
        if added
        else f"{args.system}: every connector it uses was declared already"
    )
