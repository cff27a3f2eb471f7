"""`flexfmu export SYSTEM --ssp OUT.ssp | --fmu OUT.fmu`: a system for other tools."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import EXIT_OK, SYSTEM_HELP, step_argument, system_file


def add(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("export", parents=[common], help="export a system for other tools")
    p.add_argument("system", type=system_file, help=SYSTEM_HELP)
    step_argument(p)
    target = p.add_mutually_exclusive_group(required=True)
    target.add_argument("--ssp", type=Path, help="write an SSP 1.0 archive with its FMUs and parameter sets")
    target.add_argument(
        "--fmu",
        type=Path,
        help="write the whole system as one co-simulation FMU, FMI 2.0 or (--fmi 3) 3.0 (single-rate systems; "
        "fmpy's container_fmu)",
    )
    p.add_argument(
        "--fmi", type=int, choices=(2, 3), default=2, help="with --fmu: the exported FMU's FMI version (default 2)"
    )
    p.add_argument(
        "--output",
        action="append",
        metavar="C.V",
        help="with --fmu: an output of the exported FMU (repeat; default every Real output)",
    )
    p.add_argument(
        "--input",
        action="append",
        metavar="C.V",
        help="with --fmu: an unconnected input of a component, exposed as an input (repeat)",
    )
    p.add_argument(
        "--portable",
        action="store_true",
        help="put portable builds of this project's FMUs in the export (flexfmu build --portable)",
    )
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    from ..api import build_missing
    from ..importer.errors import InputError, Problem
    from ..master import outputs
    from ..packaging.builder import portable_counterpart
    from ..ssp.resolving import load_system

    if args.ssp and args.fmi != 2:
        raise InputError(
            Problem("command line", f"--fmi {args.fmi}", "applies to --fmu only", "leave it out with --ssp")
        )

    build_missing(args.system)
    with load_system(args.system) as desc:  # what it reads, which the export must not overwrite
        inputs = desc.inputs()
    outputs.output_file(
        args.ssp or args.fmu,
        "--ssp" if args.ssp else "--fmu",
        [args.system, *inputs],
        "system.ssp" if args.ssp else "system.fmu",
    )
    fmu_for = portable_counterpart if args.portable else None
    if args.ssp:
        from ..ssp.export import export_ssp

        print(f"wrote {export_ssp(args.system, args.ssp, fmu_for=fmu_for, step=args.step)}")
    else:
        from ..ssp.container_export import export_fmu

        print(
            f"wrote {export_fmu(args.system, args.fmu, args.output or None, args.input or (), fmu_for, args.step, args.fmi)}"
        )
    return EXIT_OK
