"""Checks of a system description against the FMUs' interfaces; each finding names the file, the
element and the fix, in the resolver's problem collector `c`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..importer import graph
from ..importer.errors import InputError, Problem
from ..importer.fmu_info import FmuInfo
from ..importer.system import ComponentSpec, ConnectionSpec, Event, Ref, Value, convert
from .problems import ProblemCollector
from .reading import Binding, Connector


def _names(info: FmuInfo, causality: str) -> str:
    found = [n for n, v in info.variables.items() if v.causality == causality]
    return ", ".join(found) if found else "(none)"


def connectors(declared: list[Connector] | None, info: FmuInfo, c: ProblemCollector) -> set[str] | None:
    """Declared connectors must exist in the FMU with the same kind, type and unit. Returns the
    declared names, or None when the component declares no ssd:Connectors at all."""
    if declared is None:
        return None
    for conn in declared:
        w = conn.where
        v = info.variables.get(conn.name)
        if v is None:
            c.add(w, f"the FMU {info.path.name} has no variable {conn.name!r}", "use a variable name the FMU declares")
            continue
        if conn.kind in ("input", "output", "parameter", "calculatedParameter") and conn.kind != v.causality:
            c.add(
                w, f"declared as {conn.kind} but the FMU's variable is {v.causality}", f'declare kind="{v.causality}"'
            )
        for t, unit in conn.types:
            if t != v.type:
                c.add(w, f"declared as {t} but the FMU's variable is {v.type}", f"declare <ssc:{v.type}/>")
            elif t == "Real" and unit and unit != v.unit:
                c.add(
                    w,
                    f"declared with unit {unit!r} but the FMU's variable has unit {v.unit or '(none)'!r}",
                    f'declare <ssc:Real unit="{v.unit}"/>' if v.unit else "remove the unit attribute",
                )
    return {conn.name for conn in declared}


def declared_connectors(
    components: dict[str, ComponentSpec],
    declared: dict[str, set[str] | None],
    bindings: dict[str, list[Binding]],
    conns: list[ConnectionSpec],
    events: list[Event],
    file: Path,
    c: ProblemCollector,
) -> None:
    """Every variable a connection, binding or event names must be a declared connector of its
    component (SSP 1.0). A component that declares none is accepted with a warning (files of tools
    that leave them out). `bindings`: component -> (variable, value, where) from the file."""
    used: dict[str, dict[str, str]] = {n: {var: w for var, _, w in entries} for n, entries in bindings.items()}
    for cn in conns:
        for comp, var in (cn.source, cn.target):
            used.get(comp, {}).setdefault(var, cn.where)
    for e in events:
        used.get(e.target[0], {}).setdefault(e.target[1], e.where)
    fix_all = (
        f"run 'flexfmu validate {file} --add-connectors' to declare them from the FMUs"
        if file.suffix != ".ssp"
        else "export the archive anew with 'flexfmu export SYSTEM.ssd --ssp', which declares them"
    )
    for comp, names in used.items():
        if comp not in components:
            continue
        if declared.get(comp) is None:
            if names:
                c.warn(
                    components[comp].where,
                    f"declares no ssd:Connectors; other SSP tools need them for {', '.join(sorted(names))}: {fix_all}",
                )
            continue
        for var, where in names.items():
            v = components[comp].info.variables.get(var)
            if var not in (declared[comp] or ()) and v is not None:
                unit = f' unit="{v.unit}"' if v.type == "Real" and v.unit else ""
                c.add(
                    where,
                    f"{comp}.{var} is not a declared connector of {components[comp].where}",
                    f'add <ssd:Connector name="{var}" kind="{v.causality}"><ssc:{v.type}{unit}/></ssd:Connector> '
                    f"to its ssd:Connectors, or {fix_all}",
                )


def connections(
    components: dict[str, ComponentSpec],
    conns: list[ConnectionSpec],
    c: ProblemCollector,
    rejected: set[str] | frozenset[str] = frozenset(),
) -> None:
    """Connections between existing variables, output into input, one source per input. A connection
    of a component that was already rejected (its own problem reported) is not reported again."""
    fed: dict[Ref, str] = {}
    for cn in conns:
        if cn.source[0] in rejected or cn.target[0] in rejected:
            continue
        ok = True
        for role, (comp, var), want in (("start", cn.source, "output"), ("end", cn.target, "input")):
            spec = components.get(comp)
            if spec is None:
                c.add(
                    cn.where,
                    f"{role} element {comp!r} is not a component of the system",
                    f"use one of: {', '.join(components) or '(none)'}",
                )
                ok = False
                continue
            v = spec.info.variables.get(var)
            if v is None:
                c.add(
                    cn.where,
                    f"component {comp!r} has no variable {var!r}",
                    f"use one of its {want}s: {_names(spec.info, want)}",
                )
                ok = False
            elif v.causality != want:
                c.add(
                    cn.where,
                    f"{comp}.{var} is an {v.causality}; a connection runs from an output into an input",
                    f"connect an {want} of {comp!r}: {_names(spec.info, want)}",
                )
                ok = False
        if not ok:
            continue
        s = components[cn.source[0]].info.variables[cn.source[1]]
        t = components[cn.target[0]].info.variables[cn.target[1]]
        if s.type != t.type:
            c.add(cn.where, f"type mismatch: {s.type} output into {t.type} input", "connect variables of one type")
        elif (cn.factor, cn.offset) != (1.0, 0.0) and s.type != "Real":
            c.add(cn.where, "a LinearTransformation applies to Real connections only", "remove the transformation")
        if cn.target in fed:
            c.add(
                cn.where,
                f"input {cn.target[0]}.{cn.target[1]} is fed by two connections (also by {fed[cn.target]})",
                "remove one of the two connections",
            )
        else:
            fed[cn.target] = cn.where


def setting(
    spec: ComponentSpec, var: str, value: Any, where: str, connected: bool, c: ProblemCollector
) -> Value | None:
    """A parameter or start value for `spec`, converted to the variable's type, or None (and a problem)."""
    v = spec.info.variables.get(var)
    if v is None:
        c.add(
            where,
            f"component {spec.name!r} has no variable {var!r}",
            f"use one of its parameters: {_names(spec.info, 'parameter')}",
        )
        return None
    if v.causality == "input":
        if connected:
            c.add(
                where,
                f"{spec.name}.{var} is a connected input; its value comes from the connection",
                "set a parameter, or an input that is not connected",
            )
            return None
    elif v.causality != "parameter":
        c.add(
            where,
            f"{spec.name}.{var} is an {v.causality}, not a parameter",
            f"bind one of its parameters: {_names(spec.info, 'parameter')}",
        )
        return None
    try:
        return convert(value, v.type)
    except (TypeError, ValueError) as e:
        c.add(where, f"value {value!r} for {v.type} {spec.name}.{var}: {e}", f"give a {v.type} value")
        return None


def event_target(spec: ComponentSpec, e: Event, connected: bool, c: ProblemCollector) -> Value | None:
    var = e.target[1]
    v = spec.info.variables.get(var)
    if v is None:
        c.add(e.where, f"component {spec.name!r} has no variable {var!r}", "name an input or a tunable parameter")
        return None
    if not ((v.causality == "input" and not connected) or (v.causality == "parameter" and v.variability == "tunable")):
        c.add(
            e.where,
            f"{spec.name}.{var} is a {'connected ' if connected else ''}{v.variability} {v.causality}; "
            "events write unconnected inputs and tunable parameters only",
            "target an unconnected input or a tunable parameter",
        )
        return None
    try:
        return convert(e.value, v.type)
    except (TypeError, ValueError) as err:
        c.add(e.where, f"value {e.value!r}: {err}", f"give a {v.type} value")
        return None


def unconnected_inputs(components: dict[str, ComponentSpec], conns: list[ConnectionSpec]) -> list[Ref]:
    fed = {cn.target for cn in conns}
    return [(n, i) for n, s in components.items() for i in s.info.inputs() if (n, i) not in fed]


def algebraic_loops(components: dict[str, ComponentSpec], conns: list[ConnectionSpec], path: Path) -> None:
    loop = graph.find_algebraic_loop(components, conns)
    if loop:
        chain = " -> ".join(f"{a}.{b}" for a, b in loop)
        raise InputError(
            Problem(
                str(path),
                "Connections",
                f"algebraic loop: {chain}",
                "break the loop with a component that has no direct feedthrough (a delay or a "
                "sampled component) or remove one of its connections",
            )
        )
    try:
        graph.feedthrough_order(components, conns)
    except ValueError as e:
        raise InputError(
            Problem(
                str(path),
                "Connections",
                str(e),
                "split one of the components so that its feedthrough path runs one way",
            )
        ) from None
