"""Reading an SSP 1.0 system (an .ssd file or an .ssp archive) into a `SystemDocument`: what the
file says, as plain data, checked against the SSP 1.0 schemas (fmpy.ssp.ssd.validate_tree) and
flexfmu's annotation schema, before any FMU is opened.

Parameter files are read with fmpy.ssp.ssd.read_ssv. The rest is read here, because fmpy 0.3.32
reads only .ssp archives, drops the elements' line numbers, never applies ParameterBindings and
looks LinearTransformation up in the wrong namespace.

flexfmu reads annotations of type "org.flexfmu" (namespace FLEXFMU_NS, the elements in
flexfmu_annotations.xsd):
  - on the System:    <fx:Master baseStep="1/3000" defaultStep="0.002" algorithm="gauss-seidel"/>
                      <fx:Events><fx:Set time="2.2" variable="arm.pendulum_release" value="1"/></fx:Events>
                      <fx:Plot signals="arm.hub_angle arm.tip_a+arm.tip_b" degrees="true"/>
  - on a Component:   <fx:Stepping stepSize="1/60"/>
"""

from __future__ import annotations

import copy
import difflib
import math
import shutil
import tempfile
import urllib.parse
import zipfile
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import NamedTuple

from lxml import etree

from .. import project
from ..importer.system import ConnectionSpec, Event
from .problems import ProblemCollector
from .steps import parse_step

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "fx": "https://flexfmu.org/ssp/1",
}
FLEXFMU_NS = NS["fx"]
ANNOTATION_TYPE = "org.flexfmu"
FMU_MIME = "application/x-fmu-sharedlibrary"
SSP_MAX_BYTES = 8 * 2**30  # uncompressed size of an .ssp archive's entries, in all
SSP_MAX_ENTRIES = 20_000
SSC_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")


class Binding(NamedTuple):
    """One value a ParameterBinding gives."""

    variable: str  # the name with the binding's prefix removed
    value: str  # as the file gives it (typed later, against the FMU)
    where: str  # the file and element, for messages


@dataclass(frozen=True, kw_only=True)
class Connector:
    """An ssd:Connector a component declares: its kind and, when given, its type and unit."""

    name: str
    kind: str | None
    types: tuple[tuple[str, str | None], ...]  # (ssc type name, unit) of each type element
    where: str


@dataclass(kw_only=True)
class ComponentEntry:
    """An element of the system's ssd:Elements, as written: nothing of its FMU is known yet."""

    name: str
    tag: str  # "Component", or an element flexfmu does not take (SignalDictionaryReference, System)
    type: str  # the MIME type
    source: Path | None  # the FMU's path, resolved against the .ssd
    stepping: tuple[str, str] | None  # (stepSize text, where) of its fx:Stepping
    solver: tuple[dict[str, str], str] | None = None  # (attributes, where) of its fx:Solver
    connectors: list[Connector] | None  # None when it declares no ssd:Connectors
    bindings: list[Binding]
    problems: ProblemCollector  # its bindings' problems, reported when the component is usable
    where: str


@dataclass(kw_only=True)
class SystemDocument:
    """A system file as written, checked against the schemas; `resolving` makes it a system."""

    path: Path  # as given (an .ssd or an .ssp)
    ssd_path: Path  # the .ssd read (inside the extracted archive for an .ssp)
    name: str
    start_time: float
    stop_time: float | None
    experiment_where: str | None  # the DefaultExperiment element, when there is one
    base_step: Fraction | None
    default_step: Fraction | None
    algorithm: str
    components: list[ComponentEntry]
    system_bindings: list[Binding]
    connections: list[ConnectionSpec]
    events: list[Event]  # values still as text
    plot: tuple[tuple[str, ...], bool, str] | None  # (signals, degrees, where) of its fx:Plot
    problems: ProblemCollector = field(repr=False, default=None)  # type: ignore[assignment]
    extracted: tempfile.TemporaryDirectory[str] | None = field(repr=False, default=None)  # an .ssp's folder


def where(el: etree._Element, what: str) -> str:
    return f"{what} (line {el.sourceline})"


def read_document(path: str | Path) -> SystemDocument:
    """Read the system file at `path`. Raises InputError when it cannot be read as an SSP system at
    all (no such file, not XML, against the schemas); the problems found in its content are in the
    returned document's `problems`, for the resolver to report with its own."""
    path = Path(path)
    c = ProblemCollector(path)
    ssd_path, tree, extracted = _open(path, c)
    _schema(tree, c)
    _annotation_schema(tree, c)
    c.raise_if_any()
    root = tree.getroot()
    base = ssd_path.parent
    system = root.find("ssd:System", NS)
    start, stop, experiment = _experiment(root)
    base_step, default_step, algorithm = _master(system, c)
    components = [_component(el, base, path) for el in system.findall("ssd:Elements/*", NS)]
    system_bindings = _bindings(system, base, c, "the system")
    return SystemDocument(
        path=path,
        ssd_path=ssd_path,
        name=system.get("name") or path.stem,
        start_time=start,
        stop_time=stop,
        experiment_where=experiment,
        base_step=base_step,
        default_step=default_step,
        algorithm=algorithm,
        components=components,
        system_bindings=system_bindings,
        connections=_connections(system, c),
        events=_events(system, c),
        plot=_plot(system),
        problems=c,
        extracted=extracted,
    )


def _open(path: Path, c: ProblemCollector) -> tuple[Path, etree._ElementTree, tempfile.TemporaryDirectory[str] | None]:
    """The .ssd to read, its parsed tree, and the folder an .ssp archive was extracted into (removed
    when the last of the document and the system loaded from it is closed or collected)."""
    if not path.exists():
        near = project.nearest_shipped_systems(str(path))
        shipped = (
            f"; or a shipped system: {', '.join(near)}" if near else f" (the shipped systems are in {project.SYSTEMS})"
        )
        c.add("file", "no such file", f"give the path of an .ssd file or an .ssp archive{shipped}")
        c.raise_if_any()
    if path.is_dir():
        c.add("file", "is a directory", "give the path of an .ssd file or an .ssp archive")
        c.raise_if_any()
    if not path.is_file():  # a FIFO would block the read, a device never end it
        c.add(
            "file",
            "is not a regular file (a FIFO, device or socket)",
            "give the path of an .ssd file or an .ssp archive",
        )
        c.raise_if_any()
    if path.suffix == ".fmu":
        c.add(
            "file",
            "is an FMU, where a system (.ssd or .ssp) is expected",
            f"run 'flexfmu info {path}' to see the FMU, or put it in a system's Component",
        )
        c.raise_if_any()
    extracted = None
    if path.suffix == ".ssp":
        extracted = _extract(path, c)
        path = Path(extracted.name) / "SystemStructure.ssd"
    try:
        tree = etree.parse(str(path))
    except etree.XMLSyntaxError as e:
        c.add(f"line {e.lineno}", f"malformed XML: {e.msg}", "correct the XML syntax at that line")
        c.raise_if_any()
    except OSError as e:  # lxml's error for bytes not of the file's encoding
        c.add("file", f"cannot be read as XML: {e}", "save it as UTF-8 (or in the encoding its XML declaration names)")
        c.raise_if_any()
    return path, tree, extracted


def _extract(path: Path, c: ProblemCollector) -> tempfile.TemporaryDirectory[str]:
    """The folder into which the .ssp archive at `path` is extracted (refused where it would not fit)."""
    try:
        with zipfile.ZipFile(path) as z:
            entries = z.infolist()
            if "SystemStructure.ssd" not in z.namelist():
                c.add(
                    "archive",
                    "no SystemStructure.ssd at the top of the archive",
                    "put the system description at SystemStructure.ssd",
                )
            size = sum(e.file_size for e in entries)
            if len(entries) > SSP_MAX_ENTRIES or size > SSP_MAX_BYTES:
                c.add(
                    "archive",
                    f"{len(entries)} entries of {size / 2**20:.0f} MiB uncompressed: more than the "
                    f"{SSP_MAX_ENTRIES} entries or {SSP_MAX_BYTES / 2**30:.0f} GiB flexfmu extracts",
                    "make sure the archive is the one meant; an .ssp holds a system and its FMUs",
                )
            free = shutil.disk_usage(tempfile.gettempdir()).free
            if size > free:
                c.add(
                    "archive",
                    f"{size / 2**20:.0f} MiB uncompressed, and {tempfile.gettempdir()} has {free / 2**20:.0f} MiB free",
                    "free space there, or point TMPDIR at a folder with room",
                )
            c.raise_if_any()
            target = tempfile.TemporaryDirectory(prefix=f"flexfmu_{path.stem}_")
            z.extractall(target.name)
    except zipfile.BadZipFile:
        c.add("archive", "not a zip archive", "an .ssp file is a zip archive holding SystemStructure.ssd")
        c.raise_if_any()
    return target


def _schema(tree: etree._ElementTree, c: ProblemCollector) -> None:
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
        attributes = {
            el.get("name"): [a.get("name") for a in el.iter(f"{_XS}attribute")] for el in doc.iter(f"{_XS}element")
        }
        _ANNOTATIONS = (etree.XMLSchema(doc), top, attributes)
    return _ANNOTATIONS


def _annotation_schema(tree: etree._ElementTree, c: ProblemCollector) -> None:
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
                c.add(
                    f"line {el.sourceline}",
                    f"<{el.prefix + ':' if el.prefix else ''}{name}> is not a flexfmu annotation element",
                    f'use {", ".join(f"<fx:{t}>" for t in top[:-1])} or <fx:{top[-1]}> with xmlns:fx="{FLEXFMU_NS}"',
                )
                continue
            if schema.validate(etree.ElementTree(copy.deepcopy(el))):
                continue
            for err in schema.error_log:
                c.add(f"line {err.line or el.sourceline}", *_annotation_error(err.message, name, attributes))


def _annotation_error(message: str, name: str, attributes: dict[str, list[str]]) -> tuple[str, str]:
    """(what is wrong, the fix) of one schema error in a flexfmu annotation element `name`."""
    text = message.replace(f"{{{FLEXFMU_NS}}}", "fx:").rstrip(".")
    element = text.split("'")[1].removeprefix("fx:") if text.startswith("Element '") else name
    allowed = attributes.get(element, [])
    fix = f"<fx:{element}> takes {', '.join(allowed)}" if allowed else "see flexfmu_annotations.xsd"
    bad = text.split("attribute '")[1].split("'")[0] if "is not allowed" in text and "attribute '" in text else None
    close = difflib.get_close_matches(bad, allowed, 1, 0.6) if bad else []
    if close:
        fix = f"write {close[0]}= (attribute names are case-sensitive); {fix}"
    return text, fix


def annotation(el: etree._Element, child: str) -> etree._Element | None:
    """The fx:`child` element of an org.flexfmu annotation of `el`, if any."""
    for a in el.findall("ssd:Annotations/ssc:Annotation", NS) + el.findall("ssc:Annotations/ssc:Annotation", NS):
        if a.get("type") == ANNOTATION_TYPE:
            found = a.find(f"fx:{child}", NS)
            if found is not None:
                return found
    return None


def resolve_source(source: str, base: Path) -> Path:
    """A component's or a binding's source attribute (a relative path or a file: URI) as a path (a
    shipped system's FMU in the installed package's build folder: flexfmu/project.py)."""
    if source.startswith("file:"):
        parsed = urllib.parse.urlparse(source)
        p = Path(urllib.parse.unquote(parsed.path))
    else:
        p = Path(urllib.parse.unquote(source))
    return project.located(p if p.is_absolute() else (base / p))


def _experiment(root: etree._Element) -> tuple[float, float | None, str | None]:
    """(start, stop or None, where) of the DefaultExperiment."""
    de = root.find("ssd:DefaultExperiment", NS)
    if de is None:
        return 0.0, None, None
    stop = float(de.get("stopTime")) if de.get("stopTime") is not None else None
    return float(de.get("startTime", 0.0)), stop, where(de, "DefaultExperiment")


def _master(system: etree._Element, c: ProblemCollector) -> tuple[Fraction | None, Fraction | None, str]:
    """(baseStep, defaultStep, algorithm) of the system's fx:Master."""
    master = annotation(system, "Master")
    steps: dict[str, Fraction | None] = {"baseStep": None, "defaultStep": None}
    if master is None:
        return None, None, "gauss-seidel"
    w = where(master, "flexfmu Master annotation")
    for attr in steps:
        if master.get(attr) is not None:
            try:
                steps[attr] = parse_step(master.get(attr))
            except (ValueError, ZeroDivisionError) as e:
                c.add(w, f"{attr}: {e}", "give a positive number or fraction such as 0.002 or 1/60")
    algorithm = master.get("algorithm", "gauss-seidel")
    if algorithm not in ("gauss-seidel", "jacobi"):
        c.add(w, f"algorithm {algorithm!r} is unknown", "use gauss-seidel or jacobi")
    return steps["baseStep"], steps["defaultStep"], algorithm


def _component(el: etree._Element, base: Path, file: Path) -> ComponentEntry:
    tag = etree.QName(el).localname
    name = el.get("name")
    w = where(el, f"{tag} {name!r}")
    stepping = annotation(el, "Stepping")
    step = (
        (stepping.get("stepSize"), where(stepping, f"Stepping of {name!r}"))
        if stepping is not None and stepping.get("stepSize")
        else None
    )
    solver = annotation(el, "Solver")
    problems = ProblemCollector(file)
    bindings = _bindings(el, base, problems, f"{name!r}") if tag == "Component" else []
    source = resolve_source(el.get("source"), base) if el.get("source") is not None else None
    return ComponentEntry(
        name=name,
        tag=tag,
        type=el.get("type") or FMU_MIME,
        source=source,
        stepping=step,
        solver=(dict(solver.attrib), where(solver, f"Solver of {name!r}")) if solver is not None else None,
        connectors=_connectors(el, w),
        bindings=bindings,
        problems=problems,
        where=w,
    )


def _connectors(el: etree._Element, w: str) -> list[Connector] | None:
    declared = el.find("ssd:Connectors", NS)
    if declared is None:
        return None
    out = []
    for conn in declared.findall("ssd:Connector", NS):
        types = tuple((t, typed.get("unit")) for t in SSC_TYPES if (typed := conn.find(f"ssc:{t}", NS)) is not None)
        out.append(
            Connector(
                name=conn.get("name"),
                kind=conn.get("kind"),
                types=types,
                where=f"{w}, Connector {conn.get('name')!r} (line {conn.sourceline})",
            )
        )
    return out


def _parameter_set(pset: etree._Element) -> list[tuple[str, str, etree._Element]]:
    """(name, value text, element) of each parameter of an inline ssv:ParameterSet."""
    out = []
    for p in pset.findall("ssv:Parameters/ssv:Parameter", NS):
        for kind in ("Real", "Integer", "Boolean", "String", "Enumeration"):
            v = p.find(f"ssv:{kind}", NS)
            if v is not None:
                out.append((p.get("name"), v.get("value"), p))
                break
    return out


def _bindings(el: etree._Element, base: Path, c: ProblemCollector, what: str) -> list[Binding]:
    """Every value the ParameterBindings of an element give."""
    from fmpy.ssp.ssd import read_ssv

    values = []
    for b in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        prefix = b.get("prefix") or ""
        w = where(b, f"ParameterBinding of {what}")
        entries: list[Binding] = []
        source = b.get("source")
        if source:
            path = resolve_source(source, base)
            c.files.append(path)
            if not path.is_file():
                c.add(w, f"parameter file {path} does not exist", "correct the source attribute")
                continue
            try:
                pset = read_ssv(str(path))
            except Exception as e:
                c.add(w, f"parameter file {path} is not a valid SSV file: {e}", "fix the .ssv file")
                continue
            entries += [
                Binding(variable=p.name, value=p.value, where=f"{path}: parameter {p.name!r}") for p in pset.parameters
            ]
        for pset in b.findall("ssd:ParameterValues/ssv:ParameterSet", NS):
            entries += [
                Binding(variable=n, value=v, where=where(p, f"Parameter {n!r} of {what}"))
                for n, v, p in _parameter_set(pset)
            ]
        for name, value, at in entries:
            if not name:  # an inline Parameter without its name
                c.add(at, "the parameter has no name", "give every ssv:Parameter a name= attribute")
                continue
            if prefix and not name.startswith(prefix):
                c.add(at, f"name does not start with the binding's prefix {prefix!r}", "use the prefix or drop it")
                continue
            values.append(Binding(variable=name[len(prefix) :], value=value, where=at))
    return values


def _connections(system: etree._Element, c: ProblemCollector) -> list[ConnectionSpec]:
    connections = []
    for el in system.findall("ssd:Connections/ssd:Connection", NS):
        src = (el.get("startElement"), el.get("startConnector"))
        dst = (el.get("endElement"), el.get("endConnector"))
        w = where(el, f"Connection {src[0]}.{src[1]} -> {dst[0]}.{dst[1]}")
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
                c.add(
                    w,
                    f"LinearTransformation factor={lt.get('factor')!r} offset={lt.get('offset')!r}: not finite numbers",
                    "give finite numbers (or leave the attribute out: factor 1, offset 0)",
                )
                factor, offset = 1.0, 0.0
        connections.append(ConnectionSpec(source=src, target=dst, factor=factor, offset=offset, where=w))
    return connections


def _events(system: etree._Element, c: ProblemCollector) -> list[Event]:
    events = []
    ev = annotation(system, "Events")
    for s in ev.findall("fx:Set", NS) if ev is not None else ():
        w = where(s, "flexfmu event")
        comp, _, var = (s.get("variable") or "").partition(".")
        try:
            when = float(s.get("time"))
        except (TypeError, ValueError):
            when = math.nan
        if not math.isfinite(when):
            c.add(
                w, f"time={s.get('time')!r} is not a finite number of seconds", 'give time="seconds" on every <fx:Set/>'
            )
            continue
        events.append(Event(time=when, target=(comp, var), value=s.get("value"), where=w))
    return events


def _plot(system: etree._Element) -> tuple[tuple[str, ...], bool, str] | None:
    plot = annotation(system, "Plot")
    if plot is None:
        return None
    return (
        tuple((plot.get("signals") or "").split()),
        (plot.get("degrees") or "false").strip() in ("true", "1"),
        where(plot, "flexfmu Plot annotation"),
    )
