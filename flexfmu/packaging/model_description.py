"""Complete pythonfmu's modelDescription.xml from a model's declarations.

pythonfmu 0.7.0 writes no units, no InitialUnknowns and no output dependencies. This module adds
UnitDefinitions and units, and writes ModelStructure from what each output really depends on.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from xml.dom.minidom import parseString

from ..variables import UNITS, Variable

# FMI 2.0 order of the children of fmiModelDescription
_ORDER = [
    "ModelExchange",
    "CoSimulation",
    "UnitDefinitions",
    "TypeDefinitions",
    "LogCategories",
    "DefaultExperiment",
    "VendorAnnotations",
    "ModelVariables",
    "ModelStructure",
]


def complete(
    xml: bytes,
    variables: tuple[Variable, ...],
    description: str,
    stop_time: float = 1.0,
    step_size: float | None = None,
) -> bytes:
    """Return `xml` with units, descriptions, a DefaultExperiment (0 to `stop_time`, with the
    `step_size` of a sampled model: its sample period), canHandleVariableCommunicationStepSize
    true (every model takes any step; a sampled one acts at its own sample instants inside it),
    and a correct ModelStructure."""
    root = ET.fromstring(xml)
    _child(root, "CoSimulation").set("canHandleVariableCommunicationStepSize", "true")
    for element in root.iter():  # drop pythonfmu's indentation; it is pretty-printed anew below
        element.text = element.text.strip() or None if element.text else None
        element.tail = None
    root.set("description", description)
    declared = {v.name: v for v in variables}
    scalars = _child(root, "ModelVariables").findall("ScalarVariable")
    index = {sv.get("name", ""): i for i, sv in enumerate(scalars, start=1)}
    missing = set(declared) - set(index)
    if missing:
        raise ValueError(f"modelDescription lacks declared variables {sorted(missing)}")
    for sv in scalars:
        v = declared[sv.get("name", "")]
        sv.set("description", v.description)
        if v.unit and v.type_name == "Real":
            _child(sv, "Real").set("unit", v.unit)

    _replace(root, "UnitDefinitions", _unit_definitions(variables))
    _replace(root, "DefaultExperiment", _default_experiment(stop_time, step_size))
    _replace(root, "ModelStructure", _model_structure(variables, index))
    children = sorted(list(root), key=lambda e: _ORDER.index(e.tag) if e.tag in _ORDER else len(_ORDER))
    for c in list(root):
        root.remove(c)
    root.extend(children)
    text = ET.tostring(root, encoding="unicode")
    return parseString(text).toprettyxml(indent="  ", encoding="UTF-8")


def _child(element: ET.Element, tag: str) -> ET.Element:
    """The child `tag` that pythonfmu always writes."""
    found = element.find(tag)
    if found is None:
        raise ValueError(f"modelDescription.xml: <{element.tag}> has no <{tag}>")
    return found


def _replace(root: ET.Element, tag: str, element: ET.Element | None) -> None:
    """Put `element` (if any) in `root` in place of the child `tag` pythonfmu wrote (if any)."""
    old = root.find(tag)
    if old is not None:
        root.remove(old)
    if element is not None:
        root.append(element)


def _unit_definitions(variables: tuple[Variable, ...]) -> ET.Element | None:
    used = sorted({v.unit for v in variables if v.unit and v.type_name == "Real"})
    if not used:
        return None
    units = ET.Element("UnitDefinitions")
    for name in used:
        unit = ET.SubElement(units, "Unit", name=name)
        ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in UNITS[name].items()})
    return units


def _default_experiment(stop_time: float, step_size: float | None) -> ET.Element:
    experiment = ET.Element("DefaultExperiment", startTime="0", stopTime=repr(float(stop_time)))
    if step_size is not None:
        experiment.set("stepSize", repr(float(step_size)))
    return experiment


def _model_structure(variables: tuple[Variable, ...], index: dict[str, int]) -> ET.Element:
    """Outputs and InitialUnknowns, with each output's direct dependencies."""
    structure = ET.Element("ModelStructure")
    outputs = [v for v in variables if v.causality == "output"]
    if outputs:
        out_el = ET.SubElement(structure, "Outputs")
        init_el = ET.Element("InitialUnknowns")
        for v in outputs:
            deps = " ".join(str(i) for i in sorted(index[d] for d in v.depends_on))
            attrib = {"index": str(index[v.name]), "dependencies": deps}
            if deps:
                attrib["dependenciesKind"] = " ".join("dependent" for _ in v.depends_on)
            ET.SubElement(out_el, "Unknown", attrib)
            ET.SubElement(init_el, "Unknown", attrib)
        structure.append(init_el)
    return structure
