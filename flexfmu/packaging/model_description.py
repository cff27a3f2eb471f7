"""Complete pythonfmu's modelDescription.xml from a model's declarations.

pythonfmu 0.7.0 writes no units, no InitialUnknowns and no output dependencies. This module adds
UnitDefinitions and units, and writes ModelStructure from what each output really depends on.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from xml.dom.minidom import parseString

from ..variables import UNITS, Variable

# FMI 2.0 order of the children of fmiModelDescription
_ORDER = ["ModelExchange", "CoSimulation", "UnitDefinitions", "TypeDefinitions", "LogCategories",
          "DefaultExperiment", "VendorAnnotations", "ModelVariables", "ModelStructure"]


def complete(xml: bytes, variables: tuple[Variable, ...], description: str, stop_time: float = 1.0,
             step_size: float | None = None) -> bytes:
    """Return `xml` with units, descriptions, a DefaultExperiment (0 to `stop_time`, with the
    `step_size` of a sampled model: its sample period), canHandleVariableCommunicationStepSize
    true (every model takes any step; a sampled one acts at its own sample instants inside it),
    and a correct ModelStructure."""
    root = ET.fromstring(xml)
    root.find("CoSimulation").set("canHandleVariableCommunicationStepSize", "true")
    for element in root.iter():  # drop pythonfmu's indentation; it is pretty-printed anew below
        element.text = element.text.strip() or None if element.text else None
        element.tail = None
    root.set("description", description)
    declared = {v.name: v for v in variables}
    scalars = root.find("ModelVariables").findall("ScalarVariable")
    index = {sv.get("name"): i for i, sv in enumerate(scalars, start=1)}
    missing = set(declared) - set(index)
    if missing:
        raise ValueError(f"modelDescription lacks declared variables {sorted(missing)}")
    for sv in scalars:
        v = declared[sv.get("name")]
        sv.set("description", v.description)
        if v.unit and v.type_name == "Real":
            sv.find("Real").set("unit", v.unit)

    used = sorted({v.unit for v in variables if v.unit and v.type_name == "Real"})
    old = root.find("UnitDefinitions")
    if old is not None:
        root.remove(old)
    if used:
        units = ET.Element("UnitDefinitions")
        for name in used:
            unit = ET.SubElement(units, "Unit", name=name)
            ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in UNITS[name].items()})
        root.append(units)

    old = root.find("DefaultExperiment")
    if old is not None:
        root.remove(old)
    experiment = ET.SubElement(root, "DefaultExperiment", startTime="0", stopTime=repr(float(stop_time)))
    if step_size is not None:
        experiment.set("stepSize", repr(float(step_size)))

    old = root.find("ModelStructure")
    if old is not None:
        root.remove(old)
    structure = ET.SubElement(root, "ModelStructure")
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

    children = sorted(list(root), key=lambda e: _ORDER.index(e.tag) if e.tag in _ORDER else len(_ORDER))
    for c in list(root):
        root.remove(c)
    root.extend(children)
    text = ET.tostring(root, encoding="unicode")
    return parseString(text).toprettyxml(indent="  ", encoding="UTF-8")
