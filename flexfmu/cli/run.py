"""`flexfmu run SYSTEM`: run a system, write its CSV and plot, and print a summary."""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path
from typing import Any

from .common import EXIT_FAILED, EXIT_OK, count, load, progress_printer, since_process_start, system_arguments


def add(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("run", parents=[common], help="run a system")
    system_arguments(p)
    p.add_argument("--output", type=Path, help="CSV file of the recorded signals")
    p.add_argument(
        "--plot",
        type=Path,
        help="PNG plot of the --signal list, else of the system's fx:Plot signals, "
        "else of every recorded signal but counts; one quantity per axis",
    )
    p.add_argument("--degrees", action="store_true", help="plot angles (rad, rad/s) in degrees")
    p.add_argument(
        "--signal",
        action="append",
        default=[],
        metavar="COMPONENT.VARIABLE",
        help="record (and plot) only these outputs (repeatable)",
    )
    p.add_argument(
        "--realtime",
        type=_positive,
        nargs="?",
        const=1.0,
        metavar="FACTOR",
        help="pace simulated time to wall time (FACTOR times as fast; default 1) and report overruns",
    )
    p.add_argument(
        "--settle",
        action="append",
        default=[],
        metavar="COMPONENT.VARIABLE=BOUND",
        help="report from when |signal| stays within BOUND (repeatable)",
    )
    p.add_argument(
        "--save-state",
        type=Path,
        metavar="FILE",
        help="save the run's state at its stop time to FILE (go on from it with --resume)",
    )
    p.add_argument(
        "--resume",
        type=Path,
        metavar="FILE",
        help="go on from the state saved in FILE (by --save-state) to the stop time",
    )
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    from ..api import run_system
    from ..master.observers import RealTimePacer, SummaryObserver
    from ..master.run import recorded

    before_load = since_process_start()
    desc = load(args)
    for w in desc.warnings:
        logging.getLogger("flexfmu").warning(w)
    loading = since_process_start() - before_load
    _check_output_files(args, desc.inputs())
    signals = recorded(desc, args.signal)
    kinds = {n: desc.components[n.split(".", 1)[0]].info.variables.get(n.split(".", 1)[1]) for n in signals}
    summary = SummaryObserver(
        [n for n, v in kinds.items() if v is not None and v.type == "Boolean"], _settle_bounds(args.settle, signals)
    )
    print(f"running {desc.name} ({count(len(desc.components), 'component')}) to t = {desc.stop_time:g} s")
    if args.resume:
        print(f"resuming from {args.resume}")
    pacers = [RealTimePacer(args.realtime)] if args.realtime is not None else []
    started = time.perf_counter()
    # rows are kept in memory only for the plot: a run written to a file stays flat in memory
    result = run_system(
        desc,
        outputs=args.signal or None,
        csv=args.output,
        check=False,
        progress=None if pacers else progress_printer(),
        logging_on=args.log_level == "debug",
        observers=[summary, *pacers],
        keep_rows=args.plot is not None,
        save_state=args.save_state,
        resume=args.resume,
    )
    _print_timings(desc, summary, result, time.perf_counter() - started, before_load, loading)
    for pacer in pacers:
        _print_pacing(pacer, args.realtime)
    _print_summary(summary, kinds, finals=bool(args.signal))
    _print_lost_replies(desc, result)
    if args.output:
        print(f"wrote {args.output}")
    if args.save_state and result.failure is None:
        print(f"wrote {args.save_state} (the state at t = {desc.stop_time:g} s)")
    if args.plot and not _write_plot(args, desc, result, kinds, _events(summary)):
        return EXIT_FAILED
    if result.failure is not None:
        print(f"FAILED: {result.failure}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _check_output_files(args: argparse.Namespace, inputs: tuple[Path, ...]) -> None:
    """--output, --plot and --save-state can be written, are none of the run's `inputs` (the system
    file, its parameter files, its FMUs, a state resumed from), and are not the same file: checked
    before the run."""
    from ..importer.errors import InputError, Problem
    from ..master import outputs

    if args.output:
        outputs.output_file(args.output, "--output", [*inputs, *([args.resume] if args.resume else [])])
    if args.save_state:
        outputs.output_file(
            args.save_state, "--save-state", [*inputs, *([args.resume] if args.resume else [])], "run.state"
        )
    if args.plot:
        outputs.output_file(args.plot, "--plot", [*inputs, *([args.resume] if args.resume else [])], "plot.png")
        from ..plot import image_formats

        formats = image_formats()
        if args.plot.suffix.lstrip(".").lower() not in formats:
            raise InputError(
                Problem(
                    str(args.plot),
                    "--plot",
                    f"{args.plot.suffix or 'no suffix'} is no image format a plot can be written in",
                    f"end the name with one of: .{', .'.join(formats)}",
                )
            )
    outputs.distinct({"--output": args.output, "--plot": args.plot, "--save-state": args.save_state})


def _settle_bounds(items: list[str], recorded: list[str]) -> list[tuple[str, float]]:
    """--settle COMPONENT.VARIABLE=BOUND items, of recorded signals."""
    from ..importer.errors import InputError, Problem

    settle = []
    for item in items:
        name, _, bound = item.partition("=")
        try:
            settle.append((name, float(bound)))
        except ValueError:
            raise InputError(
                Problem(
                    "command line",
                    f"--settle {item}",
                    "the bound is not a number",
                    "write e.g. --settle arm.payload_position=0.002",
                )
            ) from None
        if name not in recorded:
            raise InputError(
                Problem(
                    "command line",
                    f"--settle {item}",
                    f"{name!r} is not recorded",
                    f"settle one of: {', '.join(recorded)}",
                )
            )
    return settle


def _print_timings(desc: Any, summary: Any, result: Any, wall: float, before_load: float, loading: float) -> None:
    whole = since_process_start()
    simulated = (summary.last_time - summary.first_time) if summary.rows else 0.0
    speed = f" ({simulated / wall:.1f}x real time)" if wall > 0 else ""
    overall = f" ({simulated / whole:.1f}x real time)" if whole > 0 else ""
    print(
        f"simulated {simulated:g} s in {wall:.2f} s of running{speed}, {whole:.2f} s since the command started"
        f"{overall}; {count(summary.rows, 'row')}"
    )
    phases = {"python and flexfmu start": before_load, "load system": loading, **result.timings}
    stepping = result.timings.get("step", 0.0)
    rate = f" ({simulated / stepping:.1f}x real time)" if stepping > 0 and simulated > 0 else ""
    print("  " + ", ".join(f"{k} {v:.2f} s" + (rate if k == "step" else "") for k, v in phases.items()))


def _print_pacing(pacer: Any, factor: float) -> None:
    p = pacer.summary()
    print(
        f"paced at {factor:g}x real time: {p['instants']} instants, {p['overruns']} overruns "
        f"(late by more than {1000 * pacer.tolerance:g} ms), lateness median {1000 * p['median_lateness_s']:.2f} ms, "
        f"99 % {1000 * p['p99_lateness_s']:.2f} ms, max {1000 * p['max_lateness_s']:.2f} ms"
    )


def _print_summary(summary: Any, kinds: dict, finals: bool) -> None:
    """When each Boolean output first turned true, final values of the others (when the signals
    were chosen), and settling times."""
    for name, value in zip(summary.names, summary.final):
        v = kinds.get(name)
        if v is not None and v.type == "Boolean":
            when = summary.first_true[name]
            print(f"  {name}: " + (f"first true at {when:.3f} s" if when is not None else "never true"))
        elif finals:
            print(f"  {name}: final {value:.6g} {v.unit if v is not None else ''}".rstrip())
    for name, bound in summary.settle:
        when = summary.settled_from.get(name)
        print(
            f"  {name}: "
            + (f"within ±{bound:g} from {when:.3f} s on" if when is not None else f"not within ±{bound:g} by the end")
        )


def _print_lost_replies(desc: Any, result: Any) -> None:
    """A hardware gateway that lost replies says so."""
    for name, spec in desc.components.items():
        lost = f"{name}.lost"
        if spec.info.model_identifier == "UdpGateway" and lost in result.signals and len(result.time):
            count = int(result[lost][-1])
            print(f"  {name}: {count} device replies lost" + (" (outputs held meanwhile)" if count else ""))


def _events(summary: Any) -> dict[str, float]:
    """What the run printed as happening, with when: each flag first true, each signal settled."""
    events = {f"{name} true": t for name, t in summary.first_true.items() if t is not None}
    events.update({f"{name} within ±{bound:g}": summary.settled_from[name] for name, bound in summary.settle})
    return {label: t for label, t in events.items() if t is not None}


def _write_plot(args: argparse.Namespace, desc: Any, result: Any, kinds: dict, events: dict[str, float]) -> bool:
    """The run's plot: the --signal list, else the system's fx:Plot axes, else every recorded signal
    but counts. False (and why, on stderr) when the file cannot be written after the run."""
    from ..plot import plot_result

    discrete = [n for n, v in kinds.items() if v is not None and v.type in ("Boolean", "Integer")]
    shown = (
        args.signal
        or [g for g in desc.plot if all(n in result.signals for n in g.split("+"))]
        or [n for n in result.signals if not (kinds.get(n) and kinds[n].type == "Integer")]
    )
    degrees = args.degrees or desc.plot_degrees
    try:
        written = plot_result(result, args.plot, shown, degrees=degrees, discrete=discrete, events=events)
        print(f"wrote {written}")
    except OSError as e:  # the place was checked before the run; it can still refuse the write
        kept = f"; {args.output} keeps every row" if args.output else ""
        print(
            f"error: {args.plot}: cannot write the plot: {e.strerror or e}. Fix: give --plot a file in a "
            f"folder you can write{kept}",
            file=sys.stderr,
        )
        return False
    return True


def _positive(text: str) -> float:
    """--realtime's FACTOR: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(
            f"FACTOR {text!r}: give a finite number > 0 (2 runs twice as fast as the clock)"
        )
    return value
