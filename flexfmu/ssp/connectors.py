"""SSP connectors: declare, on every Component of an .ssd, the connectors its connections, parameter
bindings and events use, with kind, type and unit taken from the FMU, and the units they name.

SSP 1.0 tools resolve a connection or a binding through the element's declared connectors; a file
without them is refused by other SSP masters ("No connector named 'angle_command' defined for
element 'trajectory'"). `complete` adds what is missing to a parsed tree (the export, the test and
report writers, and `flexfmu validate --add-connectors` all go through it); connectors already
declared are kept as they are (`checks.connectors` compares them with the FMU).
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

from lxml import etree

from ..importer.fmu_info import VariableInfo
from ..importer.system import SystemDescription
from .reading import NS
from .resolving import load_system

SSP_KINDS = ("input", "output", "parameter", "calculatedParameter")  # FMI causalities that are SSP kinds
TYPED = ("Real", "Integer", "Boolean", "String")  # Enumeration needs a declared enumeration: type left out


def used(desc: SystemDescription, outputs: bool = False) -> dict[str, list[str]]:
    """component -> the variables its connections, bindings and events name (and, with `outputs`,
    every output it has), in the FMU's order."""
    names: dict[str, set[str]] = {n: set(spec.parameters) for n, spec in desc.components.items()}
    if outputs:
        for n, spec in desc.components.items():
            names[n].update(v for v, info in spec.info.variables.items() if info.causality == "output")
    for cn in desc.connections:
        names[cn.source[0]].add(cn.source[1])
        names[cn.target[0]].add(cn.target[1])
    for e in desc.events:
        names[e.target[0]].add(e.target[1])
    return {n: [v for v in spec.info.variables if v in names[n]] for n, spec in desc.components.items()}


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _indent_of(el: etree._Element) -> str:
    """The whitespace that starts a line inside `el` (empty for one-line XML)."""
    text = el.text or ""
    if text.strip() or "\n" not in text:
        return ""
    return text if len(el) else text + "  "


def _connector(variable: VariableInfo, indent: str) -> etree._Element:
    conn = etree.Element(_q("ssd", "Connector"), name=variable.name, kind=variable.causality)
    if variable.type in TYPED:
        t = etree.SubElement(conn, _q("ssc", variable.type))
        if variable.type == "Real" and variable.unit:
            t.set("unit", variable.unit)
    conn.tail = indent
    return conn


def complete(tree: etree._ElementTree, desc: SystemDescription, outputs: bool = False) -> int:
    """Add to `tree` (the parsed .ssd of `desc`) every connector its components use and do not declare
    (with `outputs`, every output too: an SSP master that records connectors, as fmpy's
    simulate_ssp does, records no output that is not one), and an ssd:Units definition of every
    unit a Real connector names. Returns the number added."""
    root = tree.getroot()
    added = 0
    units: dict[str, dict[str, float]] = {}
    names = used(desc, outputs)
    for el in root.findall("ssd:System/ssd:Elements/ssd:Component", NS):
        spec = desc.components.get(el.get("name"))
        if spec is None:
            continue
        conns = el.find("ssd:Connectors", NS)
        declared = set() if conns is None else {c.get("name") for c in conns.findall("ssd:Connector", NS)}
        missing = [
            spec.info.variables[n]
            for n in names[spec.name]
            if n not in declared and spec.info.variables[n].causality in SSP_KINDS
        ]
        indent = _indent_of(el)
        if conns is None and missing:
            conns = etree.Element(_q("ssd", "Connectors"))
            if indent:
                conns.text, conns.tail, el.text = indent + "  ", el.text, indent
            el.insert(0, conns)
        for v in missing:
            if len(conns):
                conns[-1].tail = indent + "  " if indent else None
            conns.append(_connector(v, indent))
            added += 1
        if conns is None:
            continue
        for c in conns.findall("ssd:Connector", NS):
            real = c.find("ssc:Real", NS)
            if real is not None and real.get("unit") and real.get("unit") in spec.info.units:
                units.setdefault(real.get("unit"), spec.info.units[real.get("unit")])
    _declare_units(root, units)
    return added


def _declare_units(root: etree._Element, units: dict[str, dict[str, float]]) -> None:
    if not units:
        return
    el = root.find("ssd:Units", NS)
    if el is None:
        el = etree.Element(_q("ssd", "Units"))
        system = root.find("ssd:System", NS)
        after = root.find("ssd:Enumerations", NS)
        (after if after is not None else system).addnext(el)
        pretty = system.tail is not None and "\n" in system.tail
        el.text = "\n    " if pretty else None
        el.tail = system.tail
    defined = {u.get("name") for u in el.findall("ssc:Unit", NS)}
    pretty = el.text is not None and "\n" in el.text
    for name in sorted(set(units) - defined):
        if len(el):
            el[-1].tail = "\n    " if pretty else None
        unit = etree.SubElement(el, _q("ssc", "Unit"), name=name)
        etree.SubElement(unit, _q("ssc", "BaseUnit"), {k: _number(v) for k, v in units[name].items()})
        unit.tail = "\n  " if pretty else None


def _number(v: float) -> str:
    return str(int(v)) if float(v).is_integer() else repr(float(v))


def complete_file(path: Path, step: Fraction | None = None) -> int:
    """Add the missing connectors to the .ssd at `path` in place (comments and layout kept); `step`
    as for load_system, for a system whose FMUs name no step."""
    path = Path(path)
    if path.suffix != ".ssd":
        raise ValueError(f"{path}: connectors are added to .ssd files; unpack the archive or export it anew")
    desc = load_system(path, check_connectors=False, step=step)
    tree = etree.parse(str(path))
    added = complete(tree, desc)
    if added:
        # Keep the file's own prologue and root start tag (declaration, comments, namespace layout)
        # and take the rest from the tree.
        original = path.read_text()
        body = etree.tostring(tree.getroot(), encoding="unicode")
        path.write_text(original[: _end_of_start_tag(original)] + body[body.index(">") + 1 :] + "\n")
    return added


def _end_of_start_tag(text: str) -> int:
    """Index just past the root element's start tag in XML `text` (after the declaration and comments)."""
    i = text.index("<")
    while text.startswith(("<?", "<!"), i):
        end = "?>" if text.startswith("<?", i) else "-->" if text.startswith("<!--", i) else ">"
        i = text.index("<", text.index(end, i) + len(end))
    return text.index(">", i) + 1
