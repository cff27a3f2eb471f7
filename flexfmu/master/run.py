"""`execute`: run a loaded system description and return the result.

A component failure stops the run: every FMU is released as the FMI status rules allow, every row
recorded so far is kept (CSV and in memory), and the failure is raised (`check=True`) or returned
in `Result.failure`.
"""

from __future__ import annotations

import difflib
import signal
import time as clock
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from ..importer.errors import InputError, Problem
from ..importer.system import SystemDescription
from . import interrupt, snapshot
from .algorithm import FixedStepAlgorithm, cycle, end_tick
from .components import fmu_component
from .errors import ComponentFailure
from .execution import Execution
from .manipulators import ScenarioManipulator
from .observers import CsvObserver, MemoryObserver, Observer
from .result import Result
from .simulator import Simulator, SimulatorFactory


def recordable(system: SystemDescription) -> list[str]:
    """Every numeric output, as 'component.variable'."""
    return [
        f"{n}.{o}"
        for n, s in system.components.items()
        for o in s.info.outputs()
        if s.info.variables[o].type != "String"
    ]


def execute(
    desc: SystemDescription,
    *,
    outputs: Sequence[str] | None = None,
    csv: str | Path | None = None,
    check: bool = True,
    progress: Callable[[float], None] | None = None,
    logging_on: bool = False,
    observers: Sequence[Observer] = (),
    keep_rows: bool = True,
    component_factory: SimulatorFactory = fmu_component,
    save_state: str | Path | None = None,
    resume: str | Path | None = None,
) -> Result:
    """Run a loaded system. `keep_rows` False keeps no row in memory (the Result then holds none):
    for runs whose rows go to `csv` and the `observers` only, memory stays flat however long.
    `save_state` writes the run's state at its stop time to that file; `resume` goes on from the
    state in that file to the stop time, recording from the saved time (snapshot.py).
    `component_factory` makes each live component, a `Simulator` (an FMU instance: `Component`, or
    `Fmu3Component` for FMI 3.0; the tests' in-memory `flexfmu.master.fake.FakeComponent`).

    SIGINT, SIGTERM and SIGHUP stop the run at the next tick boundary (flexfmu/master/interrupt.py)
    and raise RunInterrupted with `.result`, when called in the main thread where no one else
    handles them."""
    with interrupt.handling_signals(only_if_default=True):
        names = recorded(desc, outputs)
        saved = snapshot.Saved(Path(resume), desc) if resume is not None else None
        if save_state is not None:
            snapshot.check_savable(desc, Path(save_state), *end_tick(desc), cycle(desc))
        memory = MemoryObserver() if keep_rows else None
        all_observers: list[Observer] = (
            ([memory] if memory is not None else []) + [*observers] + ([CsvObserver(Path(csv))] if csv else [])
        )
        components = {n: component_factory(s, logging_on) for n, s in desc.components.items()}
        for o in all_observers:
            o.setup(names)
        failure, stopped, timings = _simulate(
            desc, components, names, all_observers, memory, progress, saved, Path(save_state) if save_state else None
        )
        time, signals = memory.arrays() if memory is not None else (np.zeros(0), {})
        units = {n: unit_of(desc, n) for n in names}
        result = Result(desc.name, time, signals, units, failure, Path(csv) if csv else None, desc.warnings, timings)
        if stopped is not None:
            stopped.result = result
            raise stopped
        if failure is not None and check:
            failure.result = result  # type: ignore[attr-defined]
            raise failure
        return result


def unit_of(desc: SystemDescription, name: str) -> str:
    """The unit of output `name` ('component.variable'): the one its FMU declares; for an output
    that declares none, of a component whose one input is fed unscaled from an output with a unit
    (a generic Sensor measuring a torque), that unit."""
    component, variable = name.split(".", 1)
    info = desc.components[component].info
    declared = info.variables[variable].unit
    if declared:
        return declared
    inputs = [v for v in info.variables.values() if v.causality == "input"]
    feeds = [c for c in desc.connections if c.target[0] == component]
    if len(inputs) != 1 or inputs[0].unit or len(feeds) != 1 or (feeds[0].factor, feeds[0].offset) != (1.0, 0.0):
        return ""
    source_component, source_variable = feeds[0].source
    return desc.components[source_component].info.variables[source_variable].unit


def recorded(desc: SystemDescription, outputs: Sequence[str] | None) -> list[str]:
    """The signals a run records: `outputs` (InputError naming any that is no output of the
    system), or every recordable one."""
    available = recordable(desc)
    names = list(outputs) if outputs else available
    unknown = [n for n in names if n not in available]
    if unknown:
        near = sorted({m for n in unknown for m in difflib.get_close_matches(n, available, n=3, cutoff=0.6)})
        fix = f"did you mean {', '.join(near)}?" if near else f"record some of: {', '.join(available)}"
        raise InputError(Problem(str(desc.path), "outputs", f"not outputs of the system: {', '.join(unknown)}", fix))
    return names


def _simulate(
    desc: SystemDescription,
    components: Mapping[str, Simulator],
    names: list[str],
    observers: list[Observer],
    memory: MemoryObserver | None,
    progress: Callable[[float], None] | None,
    saved: snapshot.Saved | None = None,
    save_to: Path | None = None,
) -> tuple[ComponentFailure | None, interrupt.RunInterrupted | None, dict[str, float]]:
    """Instantiate, initialize and step the components to the stop time, then release every one and
    finish the observers, whatever happened: (the failure, the interruption, the phases' seconds)."""
    failure: ComponentFailure | None = None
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
        recorded = [(n.split(".", 1)[0], n.split(".", 1)[1]) for n in names]
        scenario = ScenarioManipulator(desc.events)
        start_tick = _resume(saved, components, algorithm, scenario) if saved is not None else 0
        execution = Execution(algorithm, recorded, observers, [scenario], start_tick)
        n_end = algorithm.n_end
        if memory is not None:
            memory.reserve(n_end - execution.n + 1)  # a row per tick at most, and the final instant
        with interrupt.telling(execution.stop):
            execution.simulate_until(n_end, progress)
        phase("step")
        if save_to is not None:
            snapshot.save(save_to, desc, algorithm.export_state(execution.n), execution.time, components)
    except ComponentFailure as e:
        failure = e
    except KeyboardInterrupt as e:  # RunInterrupted from a signal, or Ctrl-C where no handler is ours
        stopped = e if isinstance(e, interrupt.RunInterrupted) else interrupt.RunInterrupted(signal.SIGINT)
        if stopped.time is None:
            stopped.time = execution.time if execution is not None else desc.start_time
    finally:
        for comp in components.values():
            comp.release()
        for o in observers:
            o.finish(failure or stopped)
        phase("terminate")
    return failure, stopped, timings


def _resume(
    saved: snapshot.Saved,
    components: Mapping[str, Simulator],
    algorithm: FixedStepAlgorithm,
    scenario: ScenarioManipulator,
) -> int:
    """Go on from the saved tick: the saved FMU states and moved values, the events before it
    applied; returns the tick."""
    tick = saved.import_into(algorithm)
    saved.restore(components)
    scenario.skip_until(saved.time)
    return tick
