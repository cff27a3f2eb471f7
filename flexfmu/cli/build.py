"""`flexfmu build`: the FMUs defined in fmus/ (or in definition files given), rebuilt when changed."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import EXIT_OK


def add(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("build", parents=[common], help="build the FMUs defined in fmus/ (only those that changed)")
    p.add_argument("names", nargs="*", help="FMU names or definition files (default: all)")
    p.add_argument(
        "--out",
        type=Path,
        help="output directory (default: build/fmus, build/portable_fmus, build/fmi3_fmus or build/portable_fmi3_fmus)",
    )
    p.add_argument("--force", action="store_true", help="rebuild even when up to date")
    p.add_argument(
        "--portable",
        action="store_true",
        help="FMUs that carry their Python and packages and run where none is installed "
        "(Linux x86_64; default --out build/portable_fmus)",
    )
    p.add_argument(
        "--fmi",
        type=int,
        choices=(2, 3),
        default=2,
        help=(
            "FMI version: 2 (default) or 3 (co-simulation; a sampled model's FMU has event mode and "
            "its sample clock; default --out build/fmi3_fmus)"
        ),
    )
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    from ..packaging.builder import build_fmus

    built = []

    def say(message: str) -> None:
        print(message)
        if ": wrote " in message:
            built.append(message)

    paths = build_fmus(
        args.names, out_dir=args.out, force=args.force, progress=say, portable=args.portable, fmi=args.fmi
    )
    folders = sorted({str(p.parent) for p in paths})
    count = f"{len(paths)} FMU{'s' if len(paths) != 1 else ''}"
    print(f"{count} in {', '.join(folders) or '-'} ({len(built)} built, {len(paths) - len(built)} up to date)")
    return EXIT_OK
