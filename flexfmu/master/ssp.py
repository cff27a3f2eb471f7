"""Parse an SSP 1.0 system (.ssd file or .ssp archive) into a validated `SystemDescription`.

The XML is checked against the SSP 1.0 schemas that fmpy ships (fmpy.ssp.ssd.validate_tree) and
parameter files are read with fmpy.ssp.ssd.read_ssv. The rest is read here, because fmpy 0.3.32
reads only .ssp archives, drops the elements' line numbers, never applies ParameterBindings and
looks LinearTransformation up in the wrong namespace.

flexfmu reads two annotations of type "org.flexfmu" (namespace FLEXFMU_NS):
  - on the System:    <fx:Master baseStep="1/3000" defaultStep="0.002" algorithm="gauss-seidel"/>
                      <fx:Events><fx:Set time="2.2" variable="arm.pendulum_release" value="1"/></fx:Events>
  - on a Component:   <fx:Stepping stepSize="1/60"/>
Steps are decimal numbers or fractions ("1/60"). Without baseStep, the base tick is the largest
step that divides every component's step. A component without fx:Stepping takes the system's
defaultStep, else its FMU's DefaultExperiment stepSize, else the base tick of the others.
Connections, bindings and events must name connectors that their components declare in
ssd:Connectors (a component that declares none is accepted with a warning).
"""
from __future__ import annotations

import atexit
import copy
import difflib
import logging
import math
import shutil
import tempfile
import urllib.parse
import zipfile
import zlib
from dataclasses import replace
from fractions import Fraction
from pathlib import Path
from typing import Any, Mapping

from fmpy import platform as PLATFORM  # the binaries/<platform> folder FMUs need here
from lxml import etree

from . import checks
from .errors import InputError, Problem
from .fmu_info import FmuInfo
from .system import ComponentSpec, ConnectionSpec, Event, SystemDescription, Value

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "fx": "https://flexfmu.org/ssp/1",
}
FLEXFMU_NS = NS["fx"]
ANNOTATION_TYPE = "org.flexfmu"
FMU_MIME = "application/x-fmu-sharedlibrary"
log = logging.getLogger("flexfmu")


class _Collector:
    """Gathers every problem so that the user sees them all at once."""

    def __init__(self, file: Path):
        self.file = str(file)
        self.problems: list[Problem] = []
        self.warnings: list[str] = []
        self.files: list[Path] = []  # parameter files read

    def add(self, element: str, problem: str, fix: str) -> None:
        self.problems.append(Problem(self.file, element, problem, fix))

    def warn(self, element: str, message: str) -> None:
        self.warnings.append(f"{self.file}: {element}: {message}")

    def raise_if_any(self) -> None:
        if self.problems:
            raise InputError(self.problems)


def parse_step(text: str) -> Fraction:
    """'0.002' or '1/60' -> an exact fraction of a second (a decimal to the nearest fraction with a
    denominator up to 10^9)."""
    text = text.strip()
    try:
        exact = Fraction(text)
    except (ValueError, ZeroDivisionError):
        raise ValueError(f"step {text!r} is not a finite number of seconds") from None
    if exact <= 0:
        raise ValueError(f"step {text!r} must be positive")
    if exact < MIN_STEP:
        raise ValueError(f"step {text!r} is shorter than {float(MIN_STEP):g} s, the finest step flexfmu takes")
    return exact if "/" in text else exact.limit_denominator(10**9)


MIN_STEP = Fraction(1, 10**9)  # s
WARN_TICKS, MAX_TICKS = 10 ** 7, 10 ** 9  # base ticks of a run: warned above, refused above (unless forced)


def component_seed(seed: int, component: str) -> int:
    """A reproducible seed for `component`, distinct across components, from the run's `seed`."""
    import numpy as np

    state = np.random.SeedSequence(seed, spawn_key=(zlib.crc32(component.encode()),)).generate_state(1)
    return int(state[0] & 0x7FFFFFFF)


def _where(el: etree._Element, what: str) -> str:
    return f"{what} (line {el.sourceline})"


SSP_MAX_BYTES = 8 * 2**30  # uncompressed size of an .ssp archive's entries, in all
SSP_MAX_ENTRIES = 20_000


def _open(path: Path, c: _Collector) -> tuple[Path, etree._ElementTree]:
    """The .ssd to read (extracting an .ssp archive into a folder removed at exit) and its parsed tree."""
    if not path.exists():
        c.add("file", "no such file", "give the path of an .ssd file or an .ssp archive")
        c.raise_if_any()
    if path.is_dir():
        c.add("file", "is a directory", "give the path of an .ssd file or an .ssp archive")
        c.raise_if_any()
    if path.suffix == ".fmu":
        c.add("file", "is an FMU, where a system (.ssd or .ssp) is expected",
              f"run 'flexfmu info {path}' to see the FMU, or put it in a system's Component")
        c.raise_if_any()
    if path.suffix == ".ssp":
        try:
            with zipfile.ZipFile(path) as z:
                entries = z.infolist()
                if "SystemStructure.ssd" not in z.namelist():
                    c.add("archive", "no SystemStructure.ssd at the top of the archive",
                          "put the system description at SystemStructure.ssd")
                size = sum(e.file_size for e in entries)
                if len(entries) > SSP_MAX_ENTRIES or size > SSP_MAX_BYTES:
                    c.add("archive", f"{len(entries)} entries of {size / 2**20:.0f} MiB uncompressed: more than the "
                          f"{SSP_MAX_ENTRIES} entries or {SSP_MAX_BYTES / 2**30:.0f} GiB flexfmu extracts",
                          "make sure the archive is the one meant; an .ssp holds a system and its FMUs")
                c.raise_if_any()
                target = Path(tempfile.mkdtemp(prefix=f"flexfmu_{path.stem}_"))
                atexit.register(shutil.rmtree, target, True)  # after the run, whose FMUs are loaded from it
                z.extractall(target)
        except zipfile.BadZipFile:
            c.add("archive", "not a zip archive", "an .ssp file is a zip archive holding SystemStructure.ssd")
            c.raise_if_any()
        path = target / "SystemStructure.ssd"
    try:
        tree = etree.parse(str(path))
    except etree.XMLSyntaxError as e:
        c.add(f"line {e.lineno}", f"malformed XML: {e.msg}", "correct the XML syntax at that line")
        c.raise_if_any()
    return path, tree


def _schema(tree: etree._ElementTree, c: _Collector) -> None:
    from fmpy.ssp.ssd import validate_tree

    try:
        validate_tree(tree.getroot(), "SystemStructureDescription.xsd")
    except Exception as e:  # fmpy raises a plain Exception listing the schema errors
        for line in str(e).splitlines()[1:] or [str(e)]:
            c.add("schema", line.strip(), "make the element conform to the SSP 1.0 schema")


_ANNOTATIONS: tuple[etree.XMLSchema, list[str], dict[str, list[str]]] | None = None
_XS = "{http://www.w3.org/2001/XMLSchema}"


def _annotations() -> tuple[etree.XMLSchema, list[str], dict[str, list[str]]]:
    """flexfmu_annotations.xsd, the elements an annotation may hold, and the attributes each of its
    elements takes."""
    global _ANNOTATIONS
    if _ANNOTATIONS is None:
        doc = etree.parse(str(Path(__file__).with_name("flexfmu_annotations.xsd")))
        top = [el.get("name") for el in doc.getroot().findall(f"{_XS}element")]
        attributes = {el.get("name"): [a.get("name") for a in el.iter(f"{_XS}attribute")]
                      for el in doc.iter(f"{_XS}element")}
        _ANNOTATIONS = (etree.XMLSchema(doc), top, attributes)
    return _ANNOTATIONS


def _annotation_schema(tree: etree._ElementTree, c: _Collector) -> None:
    """Every element of an org.flexfmu annotation against flexfmu_annotations.xsd: an unknown
    element or attribute (a typo such as stepsize=) is an error, not a setting silently ignored."""
    schema, top, attributes = _annotations()
    for a in tree.getroot().iter(f"{{{NS['ssc']}}}Annotation"):
        if a.get("type") != ANNOTATION_TYPE:
            continue
        for el in a:
            if not isinstance(el.tag, str):
                continue
            name = etree.QName(el).localname
            if not el.tag.startswith(f"{{{FLEXFMU_NS}}}") or name not in top:
                c.add(f"line {el.sourceline}", f"<{el.prefix + ':' if el.prefix else ''}{name}> is not a flexfmu "
                      "annotation element", f"use {', '.join(f'<fx:{t}>' for t in top[:-1])} or <fx:{top[-1]}> "
                      f"with xmlns:fx=\"{FLEXFMU_NS}\"")
                continue
            if schema.validate(etree.ElementTree(copy.deepcopy(el))):
                continue
            for err in schema.error_log:
                text = err.message.replace(f"{{{FLEXFMU_NS}}}", "fx:").rstrip(".")
                element = text.split("'")[1].removeprefix("fx:") if text.startswith("Element '") else name
                allowed = attributes.get(element, [])
                fix = f"<fx:{element}> takes {', '.join(allowed)}" if allowed else "see flexfmu_annotations.xsd"
                bad = text.split("attribute '")[1].split("'")[0] if "is not allowed" in text else None
                close = difflib.get_close_matches(bad, allowed, 1, 0.6) if bad else []
                if close:
                    fix = f"write {close[0]}= (attribute names are case-sensitive); {fix}"
                c.add(f"line {err.line or el.sourceline}", text, fix)


def _annotation(el: etree._Element, child: str) -> etree._Element | None:
    for a in el.findall("ssd:Annotations/ssc:Annotation", NS) + el.findall("ssc:Annotations/ssc:Annotation", NS):
        if a.get("type") == ANNOTATION_TYPE:
            found = a.find(f"fx:{child}", NS)
            if found is not None:
                return found
    return None


def _resolve_source(source: str, base: Path) -> Path:
    if source.startswith("file:"):
        parsed = urllib.parse.urlparse(source)
        p = Path(urllib.parse.unquote(parsed.path))
    else:
        p = Path(urllib.parse.unquote(source))
    return p if p.is_absolute() else (base / p)


def _ensure_built(path: Path) -> None:
    """Build `path` first when it names one of this project's FMUs that is missing or stale."""
    from ..packaging import builder

    try:
        definition = builder.project_definition(path)
    except builder.BuildError:
        return
    if definition is not None and not builder.is_current(definition, builder.DEFAULT_OUT):
        builder.build_fmus([definition.name], out_dir=builder.DEFAULT_OUT)


def _parameter_set(pset: etree._Element) -> list[tuple[str, str, etree._Element]]:
    """(name, value text, element) of each parameter of an inline ssv:ParameterSet."""
    out = []
    for p in pset.findall("ssv:Parameters/ssv:Parameter", NS):
        for kind in ("Real", "Integer", "Boolean", "String", "Enumeration"):
            v = p.find(f"ssv:{kind}", NS)
            if v is not None:
                out.append((p.get("name"), v.get("value") if kind != "Enumeration" else v.get("value"), p))
                break
    return out


def _bindings(el: etree._Element, base: Path, c: _Collector, what: str) -> list[tuple[str, str, str]]:
    """(name with prefix removed, value text, where) of every binding of an element."""
    from fmpy.ssp.ssd import read_ssv

    values = []
    for b in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        prefix = b.get("prefix") or ""
        where = _where(b, f"ParameterBinding of {what}")
        entries: list[tuple[str, str, str]] = []
        source = b.get("source")
        if source:
            path = _resolve_source(source, base)
            c.files.append(path)
            if not path.is_file():
                c.add(where, f"parameter file {path} does not exist", "correct the source attribute")
                continue
            try:
                pset = read_ssv(str(path))
            except Exception as e:
                c.add(where, f"parameter file {path} is not a valid SSV file: {e}", "fix the .ssv file")
                continue
            entries += [(p.name, p.value, f"{path}: parameter {p.name!r}") for p in pset.parameters]
        for pset in b.findall("ssd:ParameterValues/ssv:ParameterSet", NS):
            entries += [(n, v, _where(p, f"Parameter {n!r} of {what}")) for n, v, p in _parameter_set(pset)]
        for name, value, w in entries:
            if prefix and not name.startswith(prefix):
                c.add(w, f"name does not start with the binding's prefix {prefix!r}", "use the prefix or drop it")
                continue
            values.append((name[len(prefix):], value, w))
    return values


def _component_step(el: etree._Element, name: str, info: FmuInfo, default_step: Fraction | None,
                    c: _Collector) -> Fraction | None | bool:
    """The communication step of a component: its fx:Stepping, else the system's defaultStep, else
    the FMU's DefaultExperiment stepSize; None when none gives one (the system's base step is taken
    later); False after a problem."""
    stepping = _annotation(el, "Stepping")
    if stepping is not None and stepping.get("stepSize"):
        try:
            return parse_step(stepping.get("stepSize"))
        except (ValueError, ZeroDivisionError) as e:
            c.add(_where(stepping, f"Stepping of {name!r}"), str(e), "give a positive step such as 0.002 or 1/60")
            return False
    if default_step is not None:
        return default_step
    if info.default_step:
        step = Fraction(info.default_step).limit_denominator(10**9)
        log.info("%s: no fx:Stepping: steps with the DefaultExperiment stepSize of %s, %s s", name, info.path.name,
                 info.default_step)
        return step
    return None


MAX_TICKS_PER_STEP = 10 ** 4  # a component step of more base steps than this is a mistake, not a design


def _shared_step(steps: dict[str, Fraction], components: dict[str, ComponentSpec], c: _Collector) -> Fraction:
    """The largest step that divides every component's step, refused (a problem in `c`) when it
    is far finer than all of them: steps such as 1/60 written as 0.0166667 share no useful step."""
    base = Fraction(math.gcd(*(s.numerator for s in steps.values())), math.lcm(*(s.denominator for s in steps.values())))
    finest = min(steps.values())
    if finest / base > MAX_TICKS_PER_STEP:
        shown = ", ".join(f"{n} {s} s" for n, s in sorted(steps.items(), key=lambda kv: kv[1]))
        c.add(components[min(steps, key=steps.get)].where,
              f"the components' steps share no step coarser than {float(base):.3g} s ({shown}): the fastest would "
              f"take {float(finest / base):.3g} base steps per step",
              "give steps that are whole multiples of one step (fractions such as 1/60 and 1/300 rather than rounded "
              "decimals), or set baseStep in the system's <fx:Master/>")
    return base


def load_system(path: str | Path, *, stop_time: float | None = None,
                parameters: Mapping[str, Any] | None = None, seed: int | None = None,
                build: bool = True, check_connectors: bool = True,
                max_ticks: int | None = MAX_TICKS, step: Fraction | str | None = None) -> SystemDescription:
    """Read, check and return the system at `path`. Raises InputError listing every problem.

    `parameters` maps "component.variable" to a value for a parameter or an unconnected input;
    `seed` derives a distinct seed for every component that has a `seed` parameter.
    Nothing is instantiated; FMUs of this project that are missing or stale are built when `build`.
    `check_connectors=False` accepts connections and bindings to undeclared connectors (for the
    code that adds them, flexfmu.master.connectors). A run of more than WARN_TICKS base steps is
    warned of, one of more than `max_ticks` refused (None: no bound; the CLI's --force). `step`
    (the CLI's --step) is the communication step of every component that no fx:Stepping, defaultStep
    or DefaultExperiment stepSize gives one; without it they take the system's base step.
    """
    path = Path(path)
    c = _Collector(path)
    if step is not None and not isinstance(step, Fraction):
        try:
            step = parse_step(str(step))
        except ValueError as e:
            c.add("step", str(e), "give a positive step in s, such as 0.002 or 1/300")
            step = None
    ssd_path, tree = _open(path, c)
    _schema(tree, c)
    _annotation_schema(tree, c)
    c.raise_if_any()
    root = tree.getroot()
    base = ssd_path.parent
    system = root.find("ssd:System", NS)
    name = system.get("name") or path.stem

    # -- experiment and master settings ------------------------------------------------------------
    start, stop = 0.0, None
    de = root.find("ssd:DefaultExperiment", NS)
    if de is not None:
        start = float(de.get("startTime", 0.0))
        stop = float(de.get("stopTime")) if de.get("stopTime") is not None else None
    if stop_time is not None:
        stop = float(stop_time)
    if stop is None:
        c.add("DefaultExperiment", "no stop time", "add stopTime to <ssd:DefaultExperiment> or pass --stop-time")
    elif not math.isfinite(stop) or not math.isfinite(start):
        c.add(_where(de, "DefaultExperiment") if de is not None and stop_time is None else "stop time",
              f"start {start} and stop {stop}: a run needs finite times", "give a finite stop time")
        stop = None
    elif not stop > start:
        c.add(_where(de, "DefaultExperiment") if de is not None and stop_time is None else "stop time",
              f"stop time {stop} is not after start time {start}", "give a stop time greater than the start time")
    master = _annotation(system, "Master")
    base_step = default_step = None
    algorithm = "gauss-seidel"
    if master is not None:
        w = _where(master, "flexfmu Master annotation")
        for attr in ("baseStep", "defaultStep"):
            if master.get(attr) is not None:
                try:
                    value = parse_step(master.get(attr))
                except (ValueError, ZeroDivisionError) as e:
                    c.add(w, f"{attr}: {e}", "give a positive number or fraction such as 0.002 or 1/60")
                    continue
                if attr == "baseStep":
                    base_step = value
                else:
                    default_step = value
        algorithm = master.get("algorithm", algorithm)
        if algorithm not in ("gauss-seidel", "jacobi"):
            c.add(w, f"algorithm {algorithm!r} is unknown", "use gauss-seidel or jacobi")

    # -- components ----------------------------------------------------------------------------------
    components: dict[str, ComponentSpec] = {}
    raw_bindings: dict[str, list[tuple[str, str, str]]] = {}
    declared: dict[str, set[str] | None] = {}
    rejected: set[str] = set()  # components with a problem of their own: nothing more is said of them
    unstepped: list[str] = []  # components that take the system's base step
    for el in system.findall("ssd:Elements/*", NS):
        tag = etree.QName(el).localname
        cname = el.get("name")
        w = _where(el, f"{tag} {cname!r}")
        if tag != "Component":
            c.add(w, f"{tag} elements are not supported", "flatten the system into FMU components")
            rejected.add(cname)
            continue
        if cname in components or cname in raw_bindings:
            c.add(w, "a component of this name exists already", "give every component a unique name")
            continue
        rejected.add(cname)  # until it is accepted below
        if "." in (cname or ""):
            c.add(w, "the name holds a '.': signals are named component.variable, so a component's name cannot",
                  f"rename it, e.g. {cname.replace('.', '_')!r}")
            continue
        if (el.get("type") or FMU_MIME) != FMU_MIME:
            c.add(w, f"type {el.get('type')!r} is not an FMU", f"use type {FMU_MIME!r}")
            continue
        source = _resolve_source(el.get("source"), base)
        if build:
            _ensure_built(source)
        if not source.is_file():
            c.add(w, f"FMU file {source} does not exist",
                  "correct the source attribute (relative to the .ssd), or run 'flexfmu build'")
            continue
        try:
            info = FmuInfo.read(source)
        except Exception as e:
            c.add(w, f"{source} is not a usable FMI 2.0 co-simulation FMU: {e}", "use an FMI 2.0 co-simulation FMU")
            continue
        if PLATFORM not in info.platforms:
            c.add(w, f"{source.name} has no binary for this platform ({PLATFORM}): it has "
                  f"{', '.join(info.platforms) or 'none'}", f"use a build of the FMU for {PLATFORM}")
            continue
        own_step = _component_step(el, cname, info, default_step, c)
        if own_step is False:
            continue
        if own_step is None:
            unstepped.append(cname)
        rejected.discard(cname)
        declared[cname] = checks.connectors(el, info, w, c, NS)
        raw_bindings[cname] = _bindings(el, base, c, f"{cname!r}")
        components[cname] = ComponentSpec(cname, source, info, own_step or Fraction(0), {}, w)

    for name_, value, w in _bindings(system, base, c, "the system"):
        comp, _, var = name_.partition(".")
        if comp in rejected:
            continue
        if comp not in components:
            c.add(w, f"{name_!r} names no component", "name parameters of system bindings 'component.variable'")
            continue
        raw_bindings[comp].append((var, value, w))

    # -- connections ---------------------------------------------------------------------------------
    connections = []
    for el in system.findall("ssd:Connections/ssd:Connection", NS):
        src = (el.get("startElement"), el.get("startConnector"))
        dst = (el.get("endElement"), el.get("endConnector"))
        w = _where(el, f"Connection {src[0]}.{src[1]} -> {dst[0]}.{dst[1]}")
        lt = el.find("ssc:LinearTransformation", NS)
        if lt is None:
            lt = el.find("ssd:LinearTransformation", NS)
        factor, offset = 1.0, 0.0
        if lt is not None:
            try:
                factor, offset = float(lt.get("factor", 1.0)), float(lt.get("offset", 0.0))
            except ValueError:
                factor = offset = math.nan
            if not (math.isfinite(factor) and math.isfinite(offset)):
                c.add(w, f"LinearTransformation factor={lt.get('factor')!r} offset={lt.get('offset')!r}: not finite "
                      "numbers", "give finite numbers (or leave the attribute out: factor 1, offset 0)")
                factor, offset = 1.0, 0.0
        connections.append(ConnectionSpec(src, dst, factor, offset, w))

    # -- events ------------------------------------------------------------------------------------------
    events = []
    ev = _annotation(system, "Events")
    if ev is not None:
        for s in ev.findall("fx:Set", NS):
            w = _where(s, "flexfmu event")
            comp, _, var = (s.get("variable") or "").partition(".")
            try:
                when = float(s.get("time"))
            except (TypeError, ValueError):
                when = math.nan
            if not math.isfinite(when):
                c.add(w, f"time={s.get('time')!r} is not a finite number of seconds",
                      "give time=\"seconds\" on every <fx:Set/>")
                continue
            events.append(Event(when, (comp, var), s.get("value"), w))

    checks.connections(components, connections, c, rejected)
    if check_connectors:
        checks.declared_connectors(components, declared, raw_bindings, connections, events, path, c)
    c.raise_if_any()

    # -- parameters: bindings, then --seed, then explicit values (which win) --------------------------------
    connected = {cn.target for cn in connections}
    settings: dict[str, dict[str, tuple[Any, str]]] = {n: {} for n in components}
    for comp, entries in raw_bindings.items():
        for var, value, w in entries:
            settings[comp][var] = (value, w)
    if seed is not None and not (isinstance(seed, int) and 0 <= seed < 2 ** 63):
        c.add("--seed", f"{seed!r} is not a seed", "give an integer of 0 or more")
        seed = None
    if seed is not None:
        for comp, spec in components.items():
            v = spec.info.variables.get("seed")
            if v is not None and v.causality == "parameter" and v.type == "Integer":
                settings[comp]["seed"] = (component_seed(int(seed), comp), f"--seed {seed}")
    for key, value in (parameters or {}).items():
        comp, _, var = key.partition(".")
        w = f"setting {key}={value}"
        if comp in rejected:
            continue
        if comp not in components or not var:
            c.add(w, f"{comp!r} is not a component of the system",
                  f"name one of: {', '.join(components)} as COMPONENT.VARIABLE")
            continue
        settings[comp][var] = (value, w)
    for comp, entries in settings.items():
        spec = components[comp]
        for var, (value, w) in entries.items():
            typed = checks.setting(spec, var, value, w, (comp, var) in connected, c)
            if typed is not None:
                spec.parameters[var] = typed

    # -- the step grid -----------------------------------------------------------------------------------
    steps = {n: s.step for n, s in components.items() if n not in unstepped}
    if step is not None:
        for n in unstepped:
            log.info("%s: no fx:Stepping and no DefaultExperiment stepSize in %s: steps with --step %s s", n,
                     components[n].source.name, step)
            components[n] = replace(components[n], step=step)
            steps[n] = step
        unstepped = []
    if base_step is None and steps:
        base_step = _shared_step(steps, components, c)
    for n in unstepped:
        if base_step is None:
            c.add(components[n].where, "no communication step: no fx:Stepping, no DefaultExperiment stepSize in "
                  "the FMU, and no other component or baseStep to take the system's base step from",
                  "run with --step H (a step in s, such as 0.002 or 1/60), or add <fx:Stepping stepSize=.../> to "
                  "the component or baseStep/defaultStep to the system's <fx:Master/>")
            continue
        log.info("%s: no fx:Stepping and no DefaultExperiment stepSize in %s: steps with the system's base step "
                 "%s s (its fastest rate)", n, components[n].source.name, base_step)
        components[n] = replace(components[n], step=base_step)
    for n, s in steps.items():
        if base_step and (s / base_step).denominator != 1:
            c.add(components[n].where, f"step {s} s is not a multiple of the base step {base_step} s",
                  "make every component step an integer multiple of baseStep")
    if stop is not None and math.isfinite(stop):  # a run ends at its stop time: last steps are shortened to it
        span = Fraction(stop - start).limit_denominator(10**9)
        for n, spec in components.items():
            if not spec.info.variable_step and spec.step and (span / spec.step).denominator != 1:
                whole = math.floor(span / spec.step)
                c.add(spec.where, f"its FMU takes no step but {spec.step} s (canHandleVariableCommunicationStepSize="
                      f"false), and t = {start:g} .. {stop:g} s is no whole number of them",
                      f"give a stop time on its grid, such as {start + float(whole * spec.step):.9g} or "
                      f"{start + float((whole + 1) * spec.step):.9g} s")

    typed_events = []
    for e in events:
        spec = components.get(e.target[0])
        if e.target[0] in rejected:
            continue
        if spec is None:
            c.add(e.where, f"{e.target[0]!r} is not a component", "name the target as component.variable")
            continue
        typed = checks.event_target(spec, e, e.target in connected, c)
        if typed is not None:
            typed_events.append(Event(e.time, e.target, typed, e.where))
    for inp in checks.unconnected_inputs(components, connections):
        c.warn(components[inp[0]].where, f"input {inp[1]!r} is not connected: its start value is used")
    if base_step and stop is not None:
        ticks = (float(stop) - start) / float(base_step)
        outputs = sum(len(spec.info.outputs()) for spec in components.values())
        if max_ticks is not None and ticks > max_ticks:
            c.add("stop time", f"t = {start:g} .. {stop:g} s is {ticks:.3g} base steps of {float(base_step):g} s, "
                  f"more than the {max_ticks:.0e} a run may take", "give a shorter stop time, or --force")
        elif ticks > WARN_TICKS:
            c.warn("stop time", f"t = {start:g} .. {stop:g} s is {ticks:.3g} base steps of {float(base_step):g} s: "
                   f"up to {ticks:.3g} rows, about {ticks * 20 * (1 + outputs) / 2**30:.1f} GiB of CSV with "
                   f"every output")
    plot, degrees = _plot(system, components, rejected, c)
    c.raise_if_any()
    checks.algebraic_loops(components, connections, path)
    return SystemDescription(path, name, start, float(stop), base_step or Fraction(1), components, connections,
                             sorted(typed_events, key=lambda e: e.time), c.warnings, algorithm, list(c.files),
                             plot, degrees)


def _plot(system: etree._Element, components: dict[str, ComponentSpec], rejected: set[str],
          c: _Collector) -> tuple[tuple[str, ...], bool]:
    """The axes of the system's default plot (fx:Plot): outputs of components, 'a.x+b.y' on one axis."""
    plot = _annotation(system, "Plot")
    if plot is None:
        return (), False
    w = _where(plot, "flexfmu Plot annotation")
    signals = tuple((plot.get("signals") or "").split())
    for signal in (one for group in signals for one in group.split("+")):
        comp, _, var = signal.partition(".")
        if comp in rejected:
            continue
        spec = components.get(comp)
        v = spec.info.variables.get(var) if spec is not None else None
        if v is None or v.causality != "output":
            c.add(w, f"{signal!r} is not an output of a component",
                  "name outputs as component.variable, separated by spaces ('+' between those that share an axis)")
    return signals, (plot.get("degrees") or "false").strip() in ("true", "1")
