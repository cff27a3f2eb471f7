"""The `flexfmu` command: build, info, validate, run."""
from __future__ import annotations

import argparse
import logging
import sys
import time
from fractions import Fraction
from pathlib import Path
from typing import Any, Callable, Sequence

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE, what a shell reports for a writer whose reader left
_IMPORTED = time.perf_counter()


def _since_process_start() -> float:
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


def _progress_printer(stream: Any = None) -> Callable[[float], None] | None:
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


def _parse_sets(items: Sequence[str]) -> dict[str, str]:
    from .master.errors import InputError, Problem

    out = {}
    for item in items:
        key, eq, value = item.partition("=")
        if not eq or "." not in key:
            raise InputError(Problem("command line", f"--set {item}", "not of the form COMPONENT.VARIABLE=VALUE",
                                     "write e.g. --set arm.tip_mass=2.93"))
        out[key.strip()] = value.strip()
    return out


def cmd_build(args: argparse.Namespace) -> int:
    from .packaging.builder import build_fmus

    build_fmus(args.names, out_dir=args.out, force=args.force, progress=print, portable=args.portable)
    return EXIT_OK


def cmd_info(args: argparse.Namespace) -> int:
    import zipfile

    from .master.errors import InputError, Problem
    from .master.fmu_info import FmuInfo

    path = Path(args.fmu)
    if not path.is_file():
        raise InputError(Problem(str(path), "file", "is a directory" if path.is_dir() else "no such file",
                                 "give the path of an .fmu file"))
    from lxml.etree import XMLSyntaxError

    try:
        info = FmuInfo.read(path)
    except (zipfile.BadZipFile, KeyError, ValueError, OSError, XMLSyntaxError) as e:
        raise InputError(Problem(str(path), "file", f"is not an FMI 2.0 co-simulation FMU ({e})",
                                 "give an .fmu archive of FMI 2.0 co-simulation")) from None
    print(f"{info.path}: {info.model_identifier} (FMI 2.0 co-simulation, guid {info.guid})")
    rows = [("name", "causality", "variability", "type", "start", "unit", "depends on", "description")]
    for v in info.variables.values():
        deps = ""
        if v.causality == "output":
            d = info.output_dependencies[v.name]
            deps = "(all inputs)" if d is None else (" ".join(d) or "-")
        rows.append((v.name, v.causality, v.variability, v.type, v.start or "", v.unit, deps, v.description))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]) - 1)]
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths)) + "  " + r[-1])
    return EXIT_OK


def cmd_validate(args: argparse.Namespace) -> int:
    from .api import build_missing, load_system
    from .master import graph
    from .ssp import MAX_TICKS

    if args.add_connectors:
        from .master.errors import InputError, Problem
        from .ssp.connectors import complete_file

        build_missing(args.system)
        try:
            added = complete_file(Path(args.system), step=args.step)
        except ValueError as e:
            raise InputError(Problem(args.system, "file", str(e), "give the .ssd file")) from None
        print(f"{args.system}: declared {added} more connectors" if added else
              f"{args.system}: every connector it uses was declared already")
    desc = load_system(args.system, stop_time=args.stop_time, parameters=_parse_sets(args.set), seed=args.seed,
                       max_ticks=None if args.force else MAX_TICKS, step=args.step)
    for w in desc.warnings:
        print(f"warning: {w}")
    order = graph.feedthrough_order(desc.components, desc.connections)
    print(f"{desc.path}: system {desc.name!r} is valid: {len(desc.components)} components, "
          f"{len(desc.connections)} connections, {len(desc.events)} events, "
          f"t = {desc.start_time:g} .. {desc.stop_time:g} s, base step {desc.base_step} s, {desc.algorithm}")
    for name in order:
        spec = desc.components[name]
        print(f"  {name:<20} {spec.info.model_identifier:<28} step {spec.step} s ({desc.decimation(name)} ticks)")
    return EXIT_OK


def cmd_run(args: argparse.Namespace) -> int:
    from .master import outputs
    from .master.errors import InputError, Problem
    from .master.observers import SummaryObserver
    from .api import load_system
    from .master.run import execute, recordable
    from .ssp import MAX_TICKS

    before_load = _since_process_start()
    desc = load_system(args.system, stop_time=args.stop_time, parameters=_parse_sets(args.set), seed=args.seed,
                       max_ticks=None if args.force else MAX_TICKS, step=args.step)
    for w in desc.warnings:
        logging.getLogger("flexfmu").warning(w)
    load = _since_process_start() - before_load
    if args.output:
        outputs.output_file(args.output, "--output", [args.system])
    if args.plot:
        outputs.output_file(args.plot, "--plot", [args.system], "plot.png")
        from .plot import image_formats

        formats = image_formats()
        if args.plot.suffix.lstrip(".").lower() not in formats:
            raise InputError(Problem(str(args.plot), "--plot", f"{args.plot.suffix or 'no suffix'} is no image format "
                                     "a plot can be written in", f"end the name with one of: .{', .'.join(formats)}"))
    outputs.distinct({"--output": args.output, "--plot": args.plot})
    recorded = args.signal or recordable(desc)
    settle = []
    for item in args.settle:
        name, _, bound = item.partition("=")
        try:
            settle.append((name, float(bound)))
        except ValueError:
            raise InputError(Problem("command line", f"--settle {item}", "the bound is not a number",
                                     "write e.g. --settle arm.payload_position=0.002")) from None
        if name not in recorded:
            raise InputError(Problem("command line", f"--settle {item}", f"{name!r} is not recorded",
                                     f"settle one of: {', '.join(recorded)}"))
    kinds = {n: desc.components[n.split(".", 1)[0]].info.variables.get(n.split(".", 1)[1]) for n in recorded}
    summary = SummaryObserver([n for n, v in kinds.items() if v is not None and v.type == "Boolean"], settle)
    print(f"running {desc.name} ({len(desc.components)} components) to t = {desc.stop_time:g} s")
    pacers = []
    if args.realtime is not None:
        from .master.observers import RealTimePacer

        pacers = [RealTimePacer(args.realtime)]
    started = time.perf_counter()
    # rows are kept in memory only for the plot: a run written to a file stays flat in memory
    result = execute(desc, outputs=args.signal or None, csv=args.output, check=False,
                     progress=None if pacers else _progress_printer(), logging_on=args.log_level == "debug",
                     observers=[summary, *pacers], keep_rows=args.plot is not None)
    wall = time.perf_counter() - started
    whole = _since_process_start()
    simulated = (summary.last_time - desc.start_time) if summary.rows else 0.0
    speed = f" ({simulated / wall:.1f}x real time)" if wall > 0 else ""
    overall = f" ({simulated / whole:.1f}x real time)" if whole > 0 else ""
    print(f"simulated {simulated:g} s in {wall:.2f} s of running{speed}, {whole:.2f} s since the command started"
          f"{overall}; {summary.rows} rows")
    phases = {"python and flexfmu start": before_load, "load system": load, **result.timings}
    stepping = result.timings.get("step", 0.0)
    rate = f" ({simulated / stepping:.1f}x real time)" if stepping > 0 and simulated > 0 else ""
    print("  " + ", ".join(f"{k} {v:.2f} s" + (rate if k == "step" else "") for k, v in phases.items()))
    for pacer in pacers:
        p = pacer.summary()
        print(f"paced at {args.realtime:g}x real time: {p['instants']} instants, {p['overruns']} overruns "
              f"(late by more than {1000 * pacer.tolerance:g} ms), lateness median {1000 * p['median_lateness_s']:.2f} ms, "
              f"99 % {1000 * p['p99_lateness_s']:.2f} ms, max {1000 * p['max_lateness_s']:.2f} ms")
    _print_summary(summary, kinds, finals=bool(args.signal))
    for name, spec in desc.components.items():  # a hardware gateway that lost replies says so
        lost = f"{name}.lost"
        if spec.info.model_identifier == "UdpGateway" and lost in result.signals and len(result.time):
            count = int(result[lost][-1])
            print(f"  {name}: {count} device replies lost" + (" (outputs held meanwhile)" if count else ""))
    if args.output:
        print(f"wrote {args.output}")
    if args.plot and not _write_plot(args, desc, result, kinds):
        return EXIT_FAILED
    if result.failure is not None:
        print(f"FAILED: {result.failure}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _write_plot(args: argparse.Namespace, desc: Any, result: Any, kinds: dict) -> bool:
    """The run's plot: the --signal list, else the system's fx:Plot axes, else every recorded signal
    but counts. False (and why, on stderr) when the file cannot be written after the run."""
    from .plot import plot_result

    discrete = [n for n, v in kinds.items() if v is not None and v.type in ("Boolean", "Integer")]
    shown = args.signal or [g for g in desc.plot if all(n in result.signals for n in g.split("+"))] or \
        [n for n in result.signals if not (kinds.get(n) and kinds[n].type == "Integer")]
    try:
        print(f"wrote {plot_result(result, args.plot, shown, degrees=args.degrees or desc.plot_degrees, discrete=discrete)}")
    except OSError as e:  # the place was checked before the run; it can still refuse the write
        kept = f"; {args.output} keeps every row" if args.output else ""
        print(f"error: {args.plot}: cannot write the plot: {e.strerror or e}. Fix: give --plot a file in a "
              f"folder you can write{kept}", file=sys.stderr)
        return False
    return True


def _whole_number(low: int, high: int, problem: str) -> Callable[[str], int]:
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


_positive = _whole_number(1, sys.maxsize, ": give a whole number of 1 or more")
_port = _whole_number(1, 65535, " is not a UDP port: give a number from 1 to 65535")


def _parse_grid(items: Sequence[str]) -> dict[str, list[str]]:
    from .master.errors import InputError, Problem

    grid = {}
    for item in items:
        key, eq, values = item.partition("=")
        if not eq or "." not in key or not values:
            raise InputError(Problem("command line", f"--grid {item}", "not of the form COMPONENT.VARIABLE=V1,V2,...",
                                     "write e.g. --grid arm.tip_mass=1.15,1.69,2.93"))
        grid[key.strip()] = [v.strip() for v in values.split(",")]
    return grid


def cmd_sweep(args: argparse.Namespace) -> int:
    from .sweeps import parse_metric, sweep

    try:
        metrics = dict(parse_metric(m) for m in args.metric)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    from .master import outputs

    outputs.output_folder(args.out, "--out")
    result = sweep(args.system, _parse_grid(args.grid), args.seeds, out=args.out, metrics=metrics,
                   stop_time=args.stop_time, workers=args.workers, scheduler=args.scheduler)
    print(f"{len(result.rows)} runs ({result.skipped} already done, {result.ran} run, {len(result.failed)} failed); "
          f"index: {result.out / 'index.csv'}")
    return EXIT_FAILED if result.failed else EXIT_OK


def cmd_device(args: argparse.Namespace) -> int:
    from .gateway.device import DEVICE_KEY_VARIABLE, Limits, serve
    from .gateway.protocol import load_key
    from .master.errors import InputError, Problem

    try:
        key = load_key(args.key_file, DEVICE_KEY_VARIABLE)
    except ValueError as e:
        raise InputError(Problem("command line", "--key-file", str(e), "give a file holding the shared key")) from None
    limits = Limits(args.max_step, args.max_saves, args.max_clients, args.idle_timeout)
    try:
        serve(args.model, args.port, args.address, key=key, limits=limits)
    except KeyboardInterrupt:
        pass
    except OSError as e:  # bind: the port is taken, or the address is not this machine's
        raise InputError(Problem(f"udp://{args.address}:{args.port}", "--port/--address",
                                 f"cannot listen there: {e.strerror}",
                                 "choose a free --port (or stop what uses it) and an --address of this machine")) from None
    return EXIT_OK


def cmd_export(args: argparse.Namespace) -> int:
    from .master import outputs

    outputs.output_file(args.ssp or args.fmu, "--ssp" if args.ssp else "--fmu", [args.system],
                        "system.ssp" if args.ssp else "system.fmu")
    from .api import build_missing
    from .packaging.builder import portable_counterpart

    build_missing(args.system)
    fmu_for = portable_counterpart if args.portable else None
    if args.ssp:
        from .ssp.export import export_ssp

        print(f"wrote {export_ssp(args.system, args.ssp, fmu_for=fmu_for, step=args.step)}")
    else:
        from .ssp.container_export import export_fmu

        print(f"wrote {export_fmu(args.system, args.fmu, args.output or None, args.input or (), fmu_for=fmu_for, step=args.step)}")
    return EXIT_OK


def cmd_report(args: argparse.Namespace) -> int:
    from .master import outputs

    outputs.output_folder(args.out, "--out")
    if args.paper == "paper-b":
        from .reports.paper_b import NOISE_LEVELS, report

        levels = tuple(args.levels.split(",")) if args.levels else tuple(NOISE_LEVELS)
        unknown = [lv for lv in levels if lv not in NOISE_LEVELS]
        if unknown:
            print(f"error: unknown noise level {', '.join(unknown)}; give some of {', '.join(NOISE_LEVELS)}",
                  file=sys.stderr)
            return EXIT_BAD_INPUT
        path = report(args.out, seeds=args.seeds or 20, workers=args.workers, levels=levels, horizon=args.horizon,
                      cutoff_seeds=args.cutoff_seeds)
        print(f"wrote {path}")
        return EXIT_OK
    if args.paper == "paper-a-adaptive":
        from .reports.paper_a_adaptive import report as report_adaptive

        print(f"wrote {report_adaptive(args.out, seeds=args.seeds or 10, workers=args.workers)}")
        return EXIT_OK
    if args.paper == "adaptive-b":
        from .reports.adaptive_b import report as report_adaptive_b

        print(f"wrote {report_adaptive_b(args.out, seeds=args.seeds or 20, workers=args.workers)}")
        return EXIT_OK
    if args.paper == "paper-a-lqg":
        from .reports.paper_a_lqg import report as report_a

        print(f"wrote {report_a(args.out)}")
        return EXIT_OK
    print(f"error: no report {args.paper!r}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _print_summary(summary, kinds: dict, finals: bool) -> None:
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
        print(f"  {name}: " + (f"within ±{bound:g} from {when:.3f} s on" if when is not None
                               else f"not within ±{bound:g} by the end"))


def _step(text: str) -> Fraction:
    """An argparse type: a communication step in s, a decimal or a fraction such as 1/300."""
    from .ssp.steps import parse_step

    try:
        return parse_step(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"{e}: give a positive step in s, such as 0.002 or 1/300") from None


def _step_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("--step", type=_step, metavar="H",
                   help="communication step (s, e.g. 0.002 or 1/300) of every component that no fx:Stepping, "
                        "defaultStep or FMU DefaultExperiment stepSize gives one")


def _system_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("system", help="system description: an .ssd file or an .ssp archive")
    _step_argument(p)
    p.add_argument("--stop-time", type=float, help="stop time (s), overriding the DefaultExperiment")
    p.add_argument("--set", action="append", default=[], metavar="COMPONENT.VARIABLE=VALUE",
                   help="set a parameter or an unconnected input (repeatable)")
    p.add_argument("--seed", type=int, help="derive a distinct, reproducible seed for every component with a seed")
    p.add_argument("--force", action="store_true",
                   help="run a system of more than 1e9 base steps (refused otherwise, as a likely mistake)")


def make_parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--log-level", default=argparse.SUPPRESS, choices=["debug", "info", "warning", "error"],
                        help="what to log, FMU messages included (debug also turns FMU logging on)")
    parser = argparse.ArgumentParser(prog="flexfmu", description="FMI co-simulation of flexible-link arms",
                                     parents=[common])
    parser.set_defaults(log_level="warning")
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name: str, **kwargs: object) -> argparse.ArgumentParser:  # every subcommand takes --log-level too
        return sub.add_parser(name, parents=[common], **kwargs)

    p = add("build", help="build the FMUs defined in fmus/ (only those that changed)")
    p.add_argument("names", nargs="*", help="FMU names or definition files (default: all)")
    p.add_argument("--out", type=Path, help="output directory (default: build/fmus, or build/portable_fmus)")
    p.add_argument("--force", action="store_true", help="rebuild even when up to date")
    p.add_argument("--portable", action="store_true",
                   help="FMUs that carry their Python and packages and run where none is installed "
                        "(Linux x86_64; default --out build/portable_fmus)")
    p.set_defaults(func=cmd_build)

    p = add("info", help="list the variables of an FMU")
    p.add_argument("fmu", help="an .fmu file")
    p.set_defaults(func=cmd_info)

    p = add("validate", help="check a system without running it")
    _system_arguments(p)
    p.add_argument("--add-connectors", action="store_true",
                   help="first declare in the .ssd, in place, every SSP connector its connections, bindings and "
                        "events use (kind, type and unit from the FMUs)")
    p.set_defaults(func=cmd_validate)

    p = add("run", help="run a system")
    _system_arguments(p)
    p.add_argument("--output", type=Path, help="CSV file of the recorded signals")
    p.add_argument("--plot", type=Path, help="PNG plot of the --signal list, else of the system's fx:Plot signals, "
                   "else of every recorded signal but counts; one quantity per axis")
    p.add_argument("--degrees", action="store_true", help="plot angles (rad, rad/s) in degrees")
    p.add_argument("--signal", action="append", default=[], metavar="COMPONENT.VARIABLE",
                   help="record (and plot) only these outputs (repeatable)")
    p.add_argument("--realtime", type=float, nargs="?", const=1.0, metavar="FACTOR",
                   help="pace simulated time to wall time (FACTOR times as fast; default 1) and report overruns")
    p.add_argument("--settle", action="append", default=[], metavar="COMPONENT.VARIABLE=BOUND",
                   help="report from when |signal| stays within BOUND (repeatable)")
    p.set_defaults(func=cmd_run)

    p = add("sweep", help="run a system over a parameter grid and noise seeds, resumably")
    p.add_argument("system", help="system description: an .ssd file or an .ssp archive")
    p.add_argument("--grid", action="append", default=[], metavar="COMPONENT.VARIABLE=V1,V2,...",
                   help="values of one parameter (repeatable; the sweep runs their cartesian product)")
    p.add_argument("--seeds", type=int, default=1, help="noise seeds 0..N-1 per grid point (default 1)")
    p.add_argument("--stop-time", type=float, help="stop time (s), overriding the DefaultExperiment")
    p.add_argument("--metric", action="append", default=[], metavar="KIND:COMPONENT.VARIABLE",
                   help="a column of the index: final, max, min, mean or rms of a signal (repeatable)")
    p.add_argument("--out", type=Path, required=True, help="directory for index.csv and runs/")
    p.add_argument("--workers", type=_positive, help="local worker processes (default: one per core)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask scheduler instead")
    p.set_defaults(func=cmd_sweep)

    p = add("device", help="serve a model over UDP for a UdpGateway FMU, as a rig would")
    p.add_argument("model", help="model name, e.g. sensor")
    p.add_argument("--port", type=_port, required=True, help="UDP port to serve on (a UdpGateway's device_port)")
    p.add_argument("--key-file", help="file holding a key shared with the gateways: every datagram is then "
                   "authenticated (default: $FLEXFMU_DEVICE_KEY, else none)")
    p.add_argument("--max-step", type=float, default=1.0, help="longest STEP a client may ask, s (default 1)")
    p.add_argument("--max-saves", type=int, default=16, help="saved states a client may keep (default 16)")
    p.add_argument("--max-clients", type=int, default=64, help="clients served at once (default 64)")
    p.add_argument("--idle-timeout", type=float, default=300.0,
                   help="s without a datagram after which a client is dropped (default 300)")
    p.add_argument("--address", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.set_defaults(func=cmd_device)

    p = add("export", help="export a system for other tools")
    p.add_argument("system", help="system description (.ssd)")
    _step_argument(p)
    target = p.add_mutually_exclusive_group(required=True)
    target.add_argument("--ssp", type=Path, help="write an SSP 1.0 archive with its FMUs and parameter sets")
    target.add_argument("--fmu", type=Path, help="write the whole system as one FMI 2.0 co-simulation FMU "
                        "(single-rate systems; fmpy's container_fmu)")
    p.add_argument("--output", action="append", metavar="C.V",
                   help="with --fmu: an output of the exported FMU (repeat; default every Real output)")
    p.add_argument("--input", action="append", metavar="C.V",
                   help="with --fmu: an unconnected input of a component, exposed as an input (repeat)")
    p.add_argument("--portable", action="store_true",
                   help="put portable builds of this project's FMUs in the export (flexfmu build --portable)")
    p.set_defaults(func=cmd_export)

    p = add("report", help="rebuild a paper's tables and figures from co-simulation")
    p.add_argument("paper", choices=["adaptive-b", "paper-a-adaptive", "paper-a-lqg", "paper-b"])
    p.add_argument("--out", type=Path, required=True, help="directory for report.md, figures and JSON")
    p.add_argument("--seeds", type=_positive, help="noise seeds per case (default 20; paper-a-adaptive 10)")
    p.add_argument("--workers", type=_positive, help="worker processes (default: one per core)")
    p.add_argument("--levels", help="noise levels, comma separated (default: low,default,high)")
    p.add_argument("--horizon", type=float, default=5.0, help="simulated seconds per run (default 5)")
    p.add_argument("--cutoff-seeds", type=int, default=5, help="seeds per cut-off of the Fig. 7 sweep")
    p.set_defaults(func=cmd_report)
    return parser


def _kept(stopped: Any, args: argparse.Namespace) -> str:
    """What an interrupted command kept, for its one line."""
    result = getattr(stopped, "result", None)
    if args.command == "run" and getattr(args, "output", None):
        return f"; every row recorded so far is in {args.output}"
    if args.command == "sweep" and result is not None:
        return f"; {result.ran} runs finished this time, {result.skipped} before; index: {result.out / 'index.csv'}"
    return ""


def main(argv: Sequence[str] | None = None) -> int:
    from .packaging.builder import BuildError
    from .master.errors import InputError

    args = make_parser().parse_args(argv)
    logging.basicConfig(level=getattr(logging, args.log_level.upper()), format="%(levelname)s %(message)s",
                        force=True)  # to the stderr of now (main may be called more than once in a process)
    try:
        if args.command in ("run", "sweep", "report"):  # stop cleanly on SIGINT, SIGTERM, SIGHUP
            from .master.interrupt import handling_signals

            with handling_signals():
                code = args.func(args)
        else:
            code = args.func(args)
        sys.stdout.flush()  # here, where a reader that left is caught, not at exit
        return code
    except BrokenPipeError:  # `flexfmu ... | head`: the reader left; say nothing more
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except KeyboardInterrupt as e:  # RunInterrupted, or Ctrl-C before the handlers were set
        from .master.interrupt import RunInterrupted

        stopped = e if isinstance(e, RunInterrupted) else RunInterrupted(2)
        print(f"{stopped}{_kept(stopped, args)}", file=sys.stderr)
        return stopped.exit_code
    except (InputError, BuildError, KeyError) as e:
        print(f"error: {e.args[0] if isinstance(e, KeyError) else e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (FileNotFoundError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
