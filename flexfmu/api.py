"""The library's entry points, as the commands use them: build the FMUs of this project that a
system names and that are missing or stale (`build_missing`), then load it (`build_and_load`), and
run one (`run_system`, which does both first).

The parts stay apart: `flexfmu.ssp.load_system` reads and checks a system and never builds,
`flexfmu.packaging` builds FMUs, and `flexfmu.master` runs a loaded description.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping, Sequence
from fractions import Fraction
from pathlib import Path
from typing import Any

from .importer.errors import InputError
from .importer.system import SystemDescription
from .master.observers import Observer
from .master.result import Result
from .master.run import execute
from .ssp.reading import SystemDocument, read_document
from .ssp.resolving import resolve
from .ssp.steps import MAX_TICKS


def build_missing(system: str | Path | SystemDocument) -> None:
    """Build this project's FMUs that the system names and that are missing or stale, saying so on
    stderr. An archive carries its FMUs; an unreadable file builds nothing (the load that follows
    reports it)."""
    from .packaging import builder

    if isinstance(system, SystemDocument):
        doc = system
    elif Path(system).suffix == ".ssp":
        return
    else:
        try:
            doc = read_document(system)
        except InputError:
            return
    builder.ensure_built(
        [e.source for e in doc.components if e.source is not None],
        progress=lambda message: print(f"flexfmu build: {message}", file=sys.stderr),
    )


def build_and_load(
    path: str | Path,
    *,
    stop_time: float | None = None,
    parameters: Mapping[str, Any] | None = None,
    seed: int | None = None,
    check_connectors: bool = True,
    max_ticks: int | None = MAX_TICKS,
    step: Fraction | str | None = None,
) -> SystemDescription:
    """`build_missing`, then `load_system` (flexfmu.ssp), reading the file once: what a command
    does with the system it is given."""
    doc = read_document(path)
    build_missing(doc)
    return resolve(
        doc,
        stop_time=stop_time,
        parameters=parameters,
        seed=seed,
        check_connectors=check_connectors,
        max_ticks=max_ticks,
        step=step,
    )


def run_system(
    system: str | Path | SystemDescription,
    *,
    stop_time: float | None = None,
    parameters: Mapping[str, Any] | None = None,
    seed: int | None = None,
    outputs: Sequence[str] | None = None,
    csv: str | Path | None = None,
    check: bool = True,
    progress: Callable[[float], None] | None = None,
    logging_on: bool = False,
    step: Fraction | str | None = None,
    save_state: str | Path | None = None,
    resume: str | Path | None = None,
    observers: Sequence[Observer] = (),
    keep_rows: bool = True,
) -> Result:
    """Run a system and return its recorded outputs.

    `system` is a path to an .ssd or .ssp (the FMUs of this project it names built first where
    missing or stale), or a loaded description (then `stop_time`, `parameters`, `seed` and `step`
    must be given to `load_system` instead). `outputs` limits what
    is recorded ('component.variable'); `csv` also writes the rows to a file as the run goes.
    `step` ('0.01', '1/300') is the step of components that nothing else gives one (--step).
    `save_state` writes the run's state at its stop time to a file; `resume` goes on from such a
    file to the stop time, recording from the saved time (flexfmu/master/snapshot.py).
    `observers` read every recorded row as well; `keep_rows` False keeps none in memory (a run
    written to `csv` then stays flat in memory however long).
    """
    if isinstance(system, SystemDescription):
        if stop_time is not None or parameters or seed is not None or step is not None:
            raise TypeError("pass stop_time, parameters, seed and step to load_system for a loaded description")
        desc = system
    else:
        desc = build_and_load(system, stop_time=stop_time, parameters=parameters, seed=seed, step=step)
    return execute(
        desc,
        outputs=outputs,
        csv=csv,
        check=check,
        progress=progress,
        logging_on=logging_on,
        save_state=save_state,
        resume=resume,
        observers=observers,
        keep_rows=keep_rows,
    )
