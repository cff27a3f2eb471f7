"""Resolving a `SystemDocument` into a validated `SystemDescription`: each component's FMU is read
(`FmuInfo`), the step grid is laid, parameters are bound and typed, and every check of
`ssp.checks` runs. Nothing is built here: the commands build missing FMUs before they load
(flexfmu/api.py).

Steps are decimal numbers or fractions ("1/60"). Without baseStep, the base tick is the largest
step that divides every component's step. A component without fx:Stepping takes the system's
defaultStep, else its FMU's DefaultExperiment stepSize, else --step, else the base tick of the
others. Connections, bindings and events must name connectors that their components declare in
ssd:Connectors (a component that declares none is accepted with a warning).
"""

from __future__ import annotations

import logging
import math
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from fractions import Fraction
from pathlib import Path
from typing import Any

from fmpy import platform as PLATFORM  # the binaries/<platform> folder FMUs need here
from fmpy import platform_tuple as PLATFORM_TUPLE  # the same, for FMI 3.0

from ..importer.fmu_info import FmuInfo
from ..importer.system import ComponentSpec, Event, Solver, SystemDescription
from . import checks
from .problems import ProblemCollector
from .reading import FMU_MIME, Binding, ComponentEntry, SystemDocument, read_document
from .steps import MAX_TICKS, MAX_TICKS_PER_STEP, WARN_TICKS, parse_step, shared_step

log = logging.getLogger("flexfmu")


def load_system(
    path: str | Path,
    *,
    stop_time: float | None = None,
    parameters: Mapping[str, Any] | None = None,
    seed: int | None = None,
    check_connectors: bool = True,
    max_ticks: int | None = MAX_TICKS,
    step: Fraction | str | None = None,
) -> SystemDescription:
    """Read, check and return the system at `path`. Raises InputError listing every problem.

    `parameters` maps "component.variable" to a value for a parameter or an unconnected input;
    `seed` derives a distinct seed for every component that has a `seed` parameter.
    Nothing is instantiated, and nothing built (flexfmu.api.build_missing builds this project's
    missing FMUs; flexfmu.api.build_and_load does both). `check_connectors=False` accepts connections and bindings to undeclared
    connectors (for the code that adds them, flexfmu.ssp.connectors). A run of more than
    WARN_TICKS base steps is warned of, one of more than `max_ticks` refused (None: no bound; the
    CLI's --force). `step` (the CLI's --step) is the communication step of every component that no
    fx:Stepping, defaultStep or DefaultExperiment stepSize gives one; without it they take the
    system's base step.
    """
    return resolve(
        read_document(path),
        stop_time=stop_time,
        parameters=parameters,
        seed=seed,
        check_connectors=check_connectors,
        max_ticks=max_ticks,
        step=step,
    )


@dataclass
class _Resolved:
    """The components accepted so far, and what the resolver learnt of each."""

    components: dict[str, ComponentSpec] = field(default_factory=dict)
    bindings: dict[str, list[Binding]] = field(default_factory=dict)
    declared: dict[str, set[str] | None] = field(default_factory=dict)
    rejected: set[str] = field(default_factory=set)  # a problem of their own: nothing more is said of them
    unstepped: list[str] = field(default_factory=list)  # no step of their own: the system's base step


def resolve(
    doc: SystemDocument,
    *,
    stop_time: float | None = None,
    parameters: Mapping[str, Any] | None = None,
    seed: int | None = None,
    check_connectors: bool = True,
    max_ticks: int | None = MAX_TICKS,
    step: Fraction | str | None = None,
) -> SystemDescription:
    """The system `doc` describes, with its FMUs read and every check passed (see load_system)."""
    c = doc.problems
    step = _command_step(step, c)
    stop = _stop_time(doc, stop_time, c)
    r = _Resolved()
    for entry in doc.components:
        _component(entry, doc.default_step, r, c)
    _system_bindings(doc.system_bindings, r, c)
    checks.connections(r.components, doc.connections, c, r.rejected)
    if check_connectors:
        checks.declared_connectors(r.components, r.declared, r.bindings, doc.connections, doc.events, doc.path, c)
    c.raise_if_any()
    connected = {cn.target for cn in doc.connections}
    _parameters(r, parameters, seed, connected, c)
    base_step = _step_grid(r, doc, step, stop, c)
    events = _typed_events(doc.events, r, connected, c)
    for inp in checks.unconnected_inputs(r.components, doc.connections):
        c.warn(r.components[inp[0]].where, f"input {inp[1]!r} is not connected: its start value is used")
    if base_step and stop is not None:
        _run_length(doc.start_time, stop, base_step, r.components, max_ticks, c)
    plot = _plot(doc, r, c)
    c.raise_if_any()
    checks.algebraic_loops(r.components, doc.connections, doc.path)
    return SystemDescription(
        path=doc.path,
        name=doc.name,
        start_time=doc.start_time,
        stop_time=float(stop),  # type: ignore[arg-type]  # a stop time, or a problem raised above
        base_step=base_step or Fraction(1),
        components=r.components,
        connections=doc.connections,
        events=sorted(events, key=lambda e: e.time),
        warnings=c.warnings,
        algorithm=doc.algorithm,
        parameter_files=list(c.files),
        plot=plot[0],
        plot_degrees=plot[1],
        extracted=doc.extracted,
    )


def component_seed(seed: int, component: str) -> int:
    """A reproducible seed for `component`, distinct across components, from the run's `seed`."""
    import numpy as np

    state = np.random.SeedSequence(seed, spawn_key=(zlib.crc32(component.encode()),)).generate_state(1)
    return int(state[0] & 0x7FFFFFFF)


def _command_step(step: Fraction | str | None, c: ProblemCollector) -> Fraction | None:
    if step is None or isinstance(step, Fraction):
        return step
    try:
        return parse_step(str(step))
    except ValueError as e:
        c.add("step", str(e), "give a positive step in s, such as 0.002 or 1/300")
        return None


def _stop_time(doc: SystemDocument, stop_time: float | None, c: ProblemCollector) -> float | None:
    """The run's stop time: the command's, else the DefaultExperiment's; None after a problem."""
    start, stop = doc.start_time, doc.stop_time if stop_time is None else float(stop_time)
    at = doc.experiment_where if doc.experiment_where and stop_time is None else "stop time"
    if stop is None:
        c.add("DefaultExperiment", "no stop time", "add stopTime to <ssd:DefaultExperiment> or pass --stop-time")
    elif not math.isfinite(stop) or not math.isfinite(start):
        c.add(at, f"start {start} and stop {stop}: a run needs finite times", "give a finite stop time")
        return None
    elif not stop > start:
        c.add(at, f"stop time {stop} is not after start time {start}", "give a stop time greater than the start time")
    return stop


class _Rejected(Exception):
    """A component left out of the system, its problem added to the collector."""


def _component(entry: ComponentEntry, default_step: Fraction | None, r: _Resolved, c: ProblemCollector) -> None:
    """Accept `entry` into `r` with its FMU's information, or reject it with a problem."""
    name, w = entry.name, entry.where
    if entry.tag != "Component":
        c.add(w, f"{entry.tag} elements are not supported", "flatten the system into FMU components")
        r.rejected.add(name)
        return
    if name in r.components or name in r.bindings:
        c.add(w, "a component of this name exists already", "give every component a unique name")
        return
    r.rejected.add(name)  # until it is accepted below
    info = _fmu(entry, c)
    if info is None:
        return
    try:
        own_step = _component_step(entry, info, default_step, c)
    except _Rejected:
        return
    if own_step is None:
        r.unstepped.append(name)
    r.rejected.discard(name)
    r.declared[name] = checks.connectors(entry.connectors, info, c)
    c.absorb(entry.problems)
    r.bindings[name] = list(entry.bindings)
    assert entry.source is not None  # _fmu found the file
    r.components[name] = ComponentSpec(
        name=name,
        source=entry.source,
        info=info,
        step=own_step or Fraction(0),
        parameters={},
        where=w,
        solver=_solver(entry, info, c),
    )


def _solver(entry: ComponentEntry, info: FmuInfo, c: ProblemCollector) -> Solver | None:
    """A Model Exchange component's integrator, from its fx:Solver (CVode's defaults without one)."""
    if info.interface != "ModelExchange":
        if entry.solver is not None and set(entry.solver[0]) - {"interface"}:
            c.warn(entry.solver[1], "a co-simulation component integrates itself: its solver settings are not used")
        return None
    given, w = entry.solver if entry.solver is not None else ({}, entry.where)
    max_step = None
    if given.get("maxStep"):
        try:
            max_step = float(parse_step(given["maxStep"]))
        except (ValueError, ZeroDivisionError) as e:
            c.add(w, f"maxStep: {e}", "give a positive step such as 0.001")
    tolerance = float(given.get("relativeTolerance", 1e-5))
    if not 0 < tolerance < 1:
        c.add(w, f"relativeTolerance {tolerance!r} is not between 0 and 1", "give one such as 1e-6")
    return Solver(name=given.get("solver", "CVode"), relative_tolerance=tolerance, max_step=max_step)


def _fmu(entry: ComponentEntry, c: ProblemCollector) -> FmuInfo | None:
    """The FMU information of a component, or None after a problem."""
    name, w, source = entry.name, entry.where, entry.source
    if "." in (name or ""):
        c.add(
            w,
            "the name holds a '.': signals are named component.variable, so a component's name cannot",
            f"rename it, e.g. {name.replace('.', '_')!r}",
        )
        return None
    if entry.type != FMU_MIME:
        c.add(w, f"type {entry.type!r} is not an FMU", f"use type {FMU_MIME!r}")
        return None
    if source is not None and source.exists() and not source.is_file():
        c.add(w, f"{source} is not a regular file (a folder, FIFO, device or socket)", "give the path of an .fmu file")
        return None
    if source is None or not source.is_file():
        c.add(
            w,
            f"FMU file {source} does not exist",
            "correct the source attribute (relative to the .ssd), or run 'flexfmu build'",
        )
        return None
    interface = entry.solver[0].get("interface") if entry.solver is not None else None
    try:
        info = FmuInfo.read(source, interface)
    except Exception as e:
        c.add(
            w,
            f"{source} is not a usable FMI 2.0 or 3.0 FMU: {e}",
            "use an FMI 2.0 or 3.0 FMU with a co-simulation or Model Exchange interface",
        )
        return None
    platform = PLATFORM_TUPLE if info.fmi_version == "3.0" else PLATFORM  # FMI 3.0 names it x86_64-linux
    if platform not in info.platforms:
        c.add(
            w,
            f"{source.name} has no binary for this platform ({platform}): it has {', '.join(info.platforms) or 'none'}",
            f"use a build of the FMU for {platform}",
        )
        return None
    return info


def _component_step(
    entry: ComponentEntry, info: FmuInfo, default_step: Fraction | None, c: ProblemCollector
) -> Fraction | None:
    """The communication step of a component: its fx:Stepping, else the system's defaultStep, else
    the FMU's DefaultExperiment stepSize; None when none gives one (the system's base step is taken
    later). _Rejected once its problem is added to `c`."""
    if entry.stepping is not None:
        text, w = entry.stepping
        try:
            return parse_step(text)
        except (ValueError, ZeroDivisionError) as e:
            c.add(w, str(e), "give a positive step such as 0.002 or 1/60")
            raise _Rejected from None
    if default_step is not None:
        return default_step
    if info.default_step:
        log.info(
            "%s: no fx:Stepping: steps with the DefaultExperiment stepSize of %s, %s s",
            entry.name,
            info.path.name,
            info.default_step,
        )
        return Fraction(info.default_step).limit_denominator(10**9)
    return None


def _system_bindings(bindings: list[Binding], r: _Resolved, c: ProblemCollector) -> None:
    """The system's own ParameterBindings ('component.variable'), added to their components'."""
    for name, value, w in bindings:
        comp, _, var = name.partition(".")
        if comp in r.rejected:
            continue
        if comp not in r.components:
            c.add(w, f"{name!r} names no component", "name parameters of system bindings 'component.variable'")
            continue
        r.bindings[comp].append(Binding(variable=var, value=value, where=w))


def _parameters(
    r: _Resolved,
    parameters: Mapping[str, Any] | None,
    seed: int | None,
    connected: set[tuple[str, str]],
    c: ProblemCollector,
) -> None:
    """Each component's parameters: bindings, then --seed, then explicit values (which win)."""
    settings: dict[str, dict[str, tuple[Any, str]]] = {n: {} for n in r.components}
    for comp, entries in r.bindings.items():
        for var, value, w in entries:
            settings[comp][var] = (value, w)
    if seed is not None and not (isinstance(seed, int) and 0 <= seed < 2**63):
        c.add("--seed", f"{seed!r} is not a seed", "give an integer of 0 or more")
        seed = None
    if seed is not None:
        for comp, spec in r.components.items():
            v = spec.info.variables.get("seed")
            if v is not None and v.causality == "parameter" and v.type == "Integer":
                settings[comp]["seed"] = (component_seed(int(seed), comp), f"--seed {seed}")
    for key, value in (parameters or {}).items():
        comp, _, var = key.partition(".")
        w = f"setting {key}={value}"
        if comp in r.rejected:
            continue
        if comp not in r.components or not var:
            c.add(
                w,
                f"{comp!r} is not a component of the system",
                f"name one of: {', '.join(r.components)} as COMPONENT.VARIABLE",
            )
            continue
        settings[comp][var] = (value, w)
    for comp, named in settings.items():
        spec = r.components[comp]
        for var, (value, w) in named.items():
            typed = checks.setting(spec, var, value, w, (comp, var) in connected, c)
            if typed is not None:
                spec.parameters[var] = typed


def _step_grid(
    r: _Resolved, doc: SystemDocument, step: Fraction | None, stop: float | None, c: ProblemCollector
) -> Fraction | None:
    """Give every component its step and return the base step: the system's baseStep, else the
    largest step that divides them all."""
    components, unstepped = r.components, list(r.unstepped)
    steps = {n: s.step for n, s in components.items() if n not in unstepped}
    if step is not None:
        for n in unstepped:
            log.info(
                "%s: no fx:Stepping and no DefaultExperiment stepSize in %s: steps with --step %s s",
                n,
                components[n].source.name,
                step,
            )
            components[n] = replace(components[n], step=step)
            steps[n] = step
        unstepped = []
    base_step = doc.base_step
    if base_step is None and steps:
        base_step = _shared_step(steps, components, c)
    for n in unstepped:
        if base_step is None:
            c.add(
                components[n].where,
                "no communication step: no fx:Stepping, no DefaultExperiment stepSize in "
                "the FMU, and no other component or baseStep to take the system's base step from",
                "run with --step H (a step in s, such as 0.002 or 1/60), or add <fx:Stepping stepSize=.../> to "
                "the component or baseStep/defaultStep to the system's <fx:Master/>",
            )
            continue
        log.info(
            "%s: no fx:Stepping and no DefaultExperiment stepSize in %s: steps with the system's base step "
            "%s s (its fastest rate)",
            n,
            components[n].source.name,
            base_step,
        )
        components[n] = replace(components[n], step=base_step)
    for n, s in steps.items():
        if base_step and (s / base_step).denominator != 1:
            c.add(
                components[n].where,
                f"step {s} s is not a multiple of the base step {base_step} s",
                "make every component step an integer multiple of baseStep",
            )
    if stop is not None and math.isfinite(stop):
        _fixed_step_fmus(doc.start_time, stop, components, c)
    return base_step


def _shared_step(steps: dict[str, Fraction], components: dict[str, ComponentSpec], c: ProblemCollector) -> Fraction:
    """The largest step that divides every component's step, refused (a problem in `c`) when it
    is far finer than all of them: steps such as 1/60 written as 0.0166667 share no useful step."""
    base = shared_step(steps)
    finest = min(steps.values())
    if finest / base > MAX_TICKS_PER_STEP:
        shown = ", ".join(f"{n} {s} s" for n, s in sorted(steps.items(), key=lambda kv: kv[1]))
        c.add(
            components[min(steps, key=lambda n: steps[n])].where,
            f"the components' steps share no step coarser than {float(base):.3g} s ({shown}): the fastest would "
            f"take {float(finest / base):.3g} base steps per step",
            "give steps that are whole multiples of one step (fractions such as 1/60 and 1/300 rather than rounded "
            "decimals), or set baseStep in the system's <fx:Master/>",
        )
    return base


def _fixed_step_fmus(start: float, stop: float, components: dict[str, ComponentSpec], c: ProblemCollector) -> None:
    """A run ends at its stop time, its last steps shortened to it: an FMU that takes one step only
    needs a run of a whole number of them."""
    span = Fraction(stop - start).limit_denominator(10**9)
    for spec in components.values():
        if not spec.info.variable_step and spec.step and (span / spec.step).denominator != 1:
            whole = math.floor(span / spec.step)
            c.add(
                spec.where,
                f"its FMU takes no step but {spec.step} s (canHandleVariableCommunicationStepSize="
                f"false), and t = {start:g} .. {stop:g} s is no whole number of them",
                f"give a stop time on its grid, such as {start + float(whole * spec.step):.9g} or "
                f"{start + float((whole + 1) * spec.step):.9g} s",
            )


def _typed_events(
    events: list[Event], r: _Resolved, connected: set[tuple[str, str]], c: ProblemCollector
) -> list[Event]:
    typed_events = []
    for e in events:
        spec = r.components.get(e.target[0])
        if e.target[0] in r.rejected:
            continue
        if spec is None:
            c.add(e.where, f"{e.target[0]!r} is not a component", "name the target as component.variable")
            continue
        typed = checks.event_target(spec, e, e.target in connected, c)
        if typed is not None:
            typed_events.append(Event(time=e.time, target=e.target, value=typed, where=e.where))
    return typed_events


def _run_length(
    start: float,
    stop: float,
    base_step: Fraction,
    components: dict[str, ComponentSpec],
    max_ticks: int | None,
    c: ProblemCollector,
) -> None:
    ticks = (float(stop) - start) / float(base_step)
    outputs = sum(len(spec.info.outputs()) for spec in components.values())
    if max_ticks is not None and ticks > max_ticks:
        c.add(
            "stop time",
            f"t = {start:g} .. {stop:g} s is {ticks:.3g} base steps of {float(base_step):g} s, "
            f"more than the {max_ticks:.0e} a run may take",
            "give a shorter stop time, or --force",
        )
    elif ticks > WARN_TICKS:
        c.warn(
            "stop time",
            f"t = {start:g} .. {stop:g} s is {ticks:.3g} base steps of {float(base_step):g} s: "
            f"up to {ticks:.3g} rows, about {ticks * 20 * (1 + outputs) / 2**30:.1f} GiB of CSV with every output",
        )


def _plot(doc: SystemDocument, r: _Resolved, c: ProblemCollector) -> tuple[tuple[str, ...], bool]:
    """The axes of the system's default plot (fx:Plot): outputs of components, 'a.x+b.y' on one axis."""
    if doc.plot is None:
        return (), False
    signals, degrees, w = doc.plot
    for signal in (one for group in signals for one in group.split("+")):
        comp, _, var = signal.partition(".")
        if comp in r.rejected:
            continue
        spec = r.components.get(comp)
        v = spec.info.variables.get(var) if spec is not None else None
        if v is None or v.causality != "output":
            c.add(
                w,
                f"{signal!r} is not an output of a component",
                "name outputs as component.variable, separated by spaces ('+' between those that share an axis)",
            )
    return signals, degrees
