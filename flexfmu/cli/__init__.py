"""The `flexfmu` command: one module a subcommand (its parser and its function), and `main`, which
parses, dispatches and turns the project's errors into one line and an exit status: bad input
(InputError, BuildError) exit 2, anything else is a defect of flexfmu's, exit 1."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from typing import Any

from . import build, device, export, info, report, run, sweep, validate
from .common import EXIT_BAD_INPUT, EXIT_BROKEN_PIPE, EXIT_FAILED

SUBCOMMANDS = (build, info, validate, run, sweep, device, export, report)  # each: add(sub, common), command(args)
INTERRUPTIBLE = ("run", "sweep", "report")  # stop cleanly on SIGINT, SIGTERM, SIGHUP


def make_parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--log-level",
        default=argparse.SUPPRESS,
        choices=["debug", "info", "warning", "error"],
        help="what to log, FMU messages included (debug also turns FMU logging on)",
    )
    parser = argparse.ArgumentParser(
        prog="flexfmu", description="FMI co-simulation of flexible-link arms", parents=[common]
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"flexfmu {__version__}")
    parser.set_defaults(log_level="warning")
    sub = parser.add_subparsers(dest="command", required=True)
    for subcommand in SUBCOMMANDS:  # every subcommand takes --log-level too
        subcommand.add(sub, common)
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
    from ..importer.errors import InputError
    from ..packaging.builder import BuildError

    args = make_parser().parse_args(argv)
    logging.basicConfig(
        level=getattr(logging, args.log_level.upper()), format="%(levelname)s %(message)s", force=True
    )  # to the stderr of now (main may be called more than once in a process)
    try:
        if args.command in INTERRUPTIBLE:
            from ..master.interrupt import handling_signals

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
        from ..master.interrupt import RunInterrupted

        stopped = e if isinstance(e, RunInterrupted) else RunInterrupted(2)
        print(f"{stopped}{_kept(stopped, args)}", file=sys.stderr)
        return stopped.exit_code
    except (InputError, BuildError) as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as e:  # a defect of flexfmu's, not the user's input: say so, and where
        logging.getLogger("flexfmu").debug("the traceback:", exc_info=True)
        print(
            f"error: flexfmu failed ({type(e).__name__}: {e}); this is a defect, not your input: "
            "run again with --log-level debug for the traceback, and report it",
            file=sys.stderr,
        )
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
