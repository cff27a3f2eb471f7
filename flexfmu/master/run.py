"""`execute`: run a loaded system description and return the result.

A component failure stops the run: every FMU is released as the FMI status rules allow, every row
recorded so far is kept (CSV and in memory), and the failure is raised (`check=True`) or returned
in `Result.failure`.
"""
from __future__ import annotations

import signal
import time as clock
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from . import interrupt
from .algorithm import FixedStepAlgorithm
from .component import Component
from .errors import ComponentFailure, InputError, Problem
from .execution import Execution
from .manipulators import ScenarioManipulator
from .observers import CsvObserver, MemoryObserver, Observer
from .result import Result
from .system import SystemDescription


def recordable(system: SystemDescription) -> list[str]:
    """Every numeric output, as 'component.variable'."""
    return [f"{n}.{o}" for n, s in system.components.items() for o in s.info.outputs()
            if s.info.variables[o].type != "String"]


def execute(desc: SystemDescription, *, outputs: Sequence[str] | None = None, csv: str | Path | None = None,
            check: bool = True, progress: Callable[[float], None] | None = None,
            logging_on: bool = False, observers: Sequence[Observer] = (), keep_rows: bool = True) -> Result:
    """Run a loaded system. `keep_rows` False keeps no row in memory (the Result then holds none):
    for runs whose rows go to `csv` and the `observers` only, memory stays flat however long.

    SIGINT, SIGTERM and SIGHUP stop the run at the next tick boundary (flexfmu/master/interrupt.py)
    and raise RunInterrupted with `.result`, when called in the main thread where no one else
    handles them."""
    with interrupt.handling_signals(only_if_default=True):
        return _execute(desc, outputs, csv, check, progress, logging_on, observers, keep_rows)


def _execute(desc: SystemDescription, outputs: Sequence[str] | None, csv: str | Path | None, check: bool,
             progress: Callable[[float], None] | None, logging_on: bool, observers: Sequence[Observer],
             keep_rows: bool) -> Result:
    available = recordable(desc)
    names = list(outputs) if outputs else available
    unknown = [n for n in names if n not in available]
    if unknown:
        raise InputError(Problem(str(desc.path), "outputs", f"not outputs of the system: {', '.join(unknown)}",
                                 f"record some of: {', '.join(available)}"))
    memory = MemoryObserver()
    all_observers: list[Observer] = ([memory] if keep_rows else []) + [*observers] + \
        ([CsvObserver(Path(csv))] if csv else [])
    components = {n: Component(s, logging_on) for n, s in desc.components.items()}
    failure: ComponentFailure | None = None
    for o in all_observers:
        o.setup(names)
    stopped: interrupt.RunInterrupted | None = None
    execution: Execution | None = None
    timings: dict[str, float] = {}
    mark = clock.perf_counter()

    def phase(name: str) -> None:
        nonlocal mark
        now = clock.perf_counter()
        timings[name] = now - mark
        mark = now

    try:
        for name, comp in components.items():
            comp.instantiate(desc.start_time, desc.stop_time)
            comp.set_values(desc.components[name].parameters)
        phase("instantiate")
        algorithm = FixedStepAlgorithm(desc, components)
        algorithm.initialize()
        phase("initialize")
        slots = [algorithm.slot_of[tuple(n.split(".", 1))] for n in names]
        execution = Execution(algorithm, slots, all_observers, [ScenarioManipulator(desc.events)])
        n_end = algorithm.n_end
        if keep_rows:
            memory.reserve(n_end + 1)  # a row per tick at most, and the final instant
        execution.simulate_until(n_end, progress)
        phase("step")
    except ComponentFailure as e:
        failure = e
    except KeyboardInterrupt as e:  # RunInterrupted from a signal, or Ctrl-C where no handler is ours
        stopped = e if isinstance(e, interrupt.RunInterrupted) else interrupt.RunInterrupted(signal.SIGINT)
        if stopped.time is None:
            stopped.time = execution.time if execution is not None else desc.start_time
    finally:
        for comp in components.values():
            comp.release()
        for o in all_observers:
            o.finish(failure or stopped)
        phase("terminate")
    if keep_rows:
        time, signals = memory.arrays()
    else:
        time, signals = np.zeros(0), {}
    units = {}
    for n in names:
        comp, var = n.split(".", 1)
        units[n] = desc.components[comp].info.variables[var].unit
    result = Result(desc.name, time, signals, units, failure, Path(csv) if csv else None, desc.warnings,
                    timings)
    if stopped is not None:
        stopped.result = result
        raise stopped
    if failure is not None and check:
        failure.result = result  # type: ignore[attr-defined]
        raise failure
    return result
