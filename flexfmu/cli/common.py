"""What the subcommands share: exit codes, argument types and arguments, the progress bar."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from fractions import Fraction
from pathlib import Path
from typing import Any

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def count(n: int, thing: str, things: str | None = None) -> str:
    """'1 tick', '3 ticks': a number and its noun, singular or plural."""
    return f"{n} {thing if n == 1 else things or thing + 's'}"


EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE, what a shell reports for a writer whose reader left
_IMPORTED = time.perf_counter()


def since_process_start() -> float:
    """Wall seconds since this process started (Linux: from /proc, interpreter start-up included;
    elsewhere since this module was imported)."""
    import os

    try:
        with open("/proc/self/stat") as f:
            start_ticks = int(f.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
        return max(0.0, uptime - start_ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError):
        return time.perf_counter() - _IMPORTED


def progress_printer(stream: Any = None) -> Callable[[float], None] | None:
    """A progress bar on `stream` (stderr) when it is a terminal, else None."""
    stream = stream or sys.stderr  # the stderr of now, not of when this module was imported
    if not stream.isatty():
        return None
    last = [0.0]

    def show(fraction: float) -> None:
        now = time.monotonic()
        if now - last[0] < 0.2 and fraction < 1:
            return
        last[0] = now
        bar = "#" * int(30 * fraction)
        stream.write(f"\r  [{bar:<30}] {100 * fraction:5.1f}%")
        if fraction >= 1:
            stream.write("\n")
        stream.flush()

    return show


def parse_sets(items: Sequence[str]) -> dict[str, str]:
    """--set COMPONENT.VARIABLE=VALUE items as a mapping."""
    from ..importer.errors import InputError, Problem

    out = {}
    for item in items:
        key, eq, value = item.partition("=")
        if not eq or "." not in key:
            raise InputError(
                Problem(
                    "command line",
                    f"--set {item}",
                    "not of the form COMPONENT.VARIABLE=VALUE",
                    "write e.g. --set arm.tip_mass=2.93",
                )
            )
        out[key.strip()] = value.strip()
    return out


def whole_number(low: int, high: int, problem: str) -> Callable[[str], int]:
    """An argparse type: an integer from `low` to `high`, else `problem` (after the text given)."""

    def parse(text: str) -> int:
        try:
            number = int(text)
        except ValueError:
            number = low - 1
        if not low <= number <= high:
            raise argparse.ArgumentTypeError(f"{text!r}{problem}")
        return number

    return parse


positive = whole_number(1, sys.maxsize, ": give a whole number of 1 or more")
non_negative = whole_number(0, sys.maxsize, ": give a whole number of 0 or more")
port = whole_number(1, 65535, " is not a UDP port: give a number from 1 to 65535")


def step(text: str) -> Fraction:
    """An argparse type: a communication step in s, a decimal or a fraction such as 1/300."""
    from ..ssp.steps import parse_step

    try:
        return parse_step(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"{e}: give a positive step in s, such as 0.002 or 1/300") from None


def step_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--step",
        type=step,
        metavar="H",
        help="communication step (s, e.g. 0.002 or 1/300) of every component that no fx:Stepping, "
        "defaultStep or FMU DefaultExperiment stepSize gives one",
    )


def system_file(text: str) -> str:
    """An argparse type: a system file's path; one that does not exist here but names a system that
    ships with flexfmu ('systems/paper_b/experiment1.ssd', 'paper_b/experiment1.ssd') is that one."""
    from ..project import shipped_system

    if Path(text).exists():
        return text
    shipped = shipped_system(text)
    if shipped is None:
        return text  # the load says there is no such file
    print(f"flexfmu: {text}: the system that ships with flexfmu, {shipped}", file=sys.stderr)
    return str(shipped)


SYSTEM_HELP = "system description: an .ssd file or an .ssp archive (or a shipped one: systems/paper_b/experiment1.ssd)"


def system_arguments(p: argparse.ArgumentParser) -> None:
    """The system to load and how: the arguments of validate and run."""
    p.add_argument("system", type=system_file, help=SYSTEM_HELP)
    step_argument(p)
    p.add_argument("--stop-time", type=float, help="stop time (s), overriding the DefaultExperiment")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="COMPONENT.VARIABLE=VALUE",
        help="set a parameter or an unconnected input (repeatable)",
    )
    p.add_argument("--seed", type=int, help="derive a distinct, reproducible seed for every component with a seed")
    p.add_argument(
        "--force",
        action="store_true",
        help="run a system of more than 1e9 base steps (refused otherwise, as a likely mistake)",
    )


def load(args: argparse.Namespace) -> Any:
    """The system of validate's and run's arguments, loaded (this project's FMUs it needs built)."""
    from ..api import build_and_load
    from ..ssp import MAX_TICKS

    return build_and_load(
        args.system,
        stop_time=args.stop_time,
        parameters=parse_sets(args.set),
        seed=args.seed,
        max_ticks=None if args.force else MAX_TICKS,
        step=args.step,
    )
