"""Complete pythonfmu's modelDescription.xml from a model's declarations.

pythonfmu 0.7.0 writes no units, no InitialUnknowns and no output dependencies. This module adds
UnitDefinitions and units, and writes ModelStructure from what each output really depends on. A
model with continuous states gets Model Exchange beside co-simulation: the ModelExchange element,
its derivative variables der(x) declared as such, and ModelStructure's Derivatives.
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
    states: tuple[str, ...] = (),
) -> bytes:
    """Return `xml` with units, descriptions, a DefaultExperiment (0 to `stop_time`, with the
    `step_size` of a sampled model: its sample period), canHandleVariableCommunicationStepSize
    true (every model takes any step; a sampled one acts at its own sample instants inside it),
    and a correct ModelStructure; with continuous `states`, Model Exchange too."""
    root = ET.fromstring(xml)
    co_simulation = _child(root, "CoSimulation")
    co_simulation.set("canHandleVariableCommunicationStepSize", "true")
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
    derivatives = {f"der({x})": x for x in states}
    for sv in scalars:
        name = sv.get("name", "")
        if name in derivatives:
            x = declared[derivatives[name]]
            sv.set("description", f"Derivative of {x.name}")
            _child(sv, "Real").set("derivative", str(index[x.name]))
            if _per_second(x.unit):
                _child(sv, "Real").set("unit", _per_second(x.unit))
            continue
        v = declared[name]
        sv.set("description", v.description)
        if v.unit and v.type_name == "Real":
            _child(sv, "Real").set("unit", v.unit)
    if states:
        _model_exchange(root, co_simulation)

    _replace(root, "UnitDefinitions", _unit_definitions(variables, states))
    _replace(root, "DefaultExperiment", _default_experiment(stop_time, step_size))
    _replace(root, "ModelStructure", _model_structure(variables, index, states))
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


def _model_exchange(root: ET.Element, co_simulation: ET.Element) -> None:
    """The ModelExchange element, with the co-simulation's identifier and state capabilities, and
    no event indicators (a flexfmu model has none)."""
    kept = ("modelIdentifier", "canGetAndSetFMUstate", "canSerializeFMUstate", "canNotUseMemoryManagementFunctions")
    attrib = {k: co_simulation.get(k, "") for k in kept if co_simulation.get(k) is not None}
    attrib["completedIntegratorStepNotNeeded"] = "true"
    root.append(ET.Element("ModelExchange", attrib))
    root.set("numberOfEventIndicators", "0")


def _per_second(unit: str) -> str:
    """The declared unit of a quantity in `unit` per second ("" when flexfmu declares none)."""
    if not unit:
        return ""
    exponents = dict(UNITS[unit])
    exponents["s"] = exponents.get("s", 0) - 1
    wanted = {k: e for k, e in exponents.items() if e}
    return next((name for name, e in UNITS.items() if name and e == wanted), "")


def _unit_definitions(variables: tuple[Variable, ...], states: tuple[str, ...] = ()) -> ET.Element | None:
    names = {v.unit for v in variables if v.unit and v.type_name == "Real"}
    names |= {_per_second(v.unit) for v in variables if v.name in states and _per_second(v.unit)}
    used = sorted(names)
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


def _model_structure(
    variables: tuple[Variable, ...], index: dict[str, int], states: tuple[str, ...] = ()
) -> ET.Element:
    """Outputs (each with the inputs it depends on directly), the derivatives of the continuous
    `states` (dependencies undeclared: on every known) and InitialUnknowns."""
    structure = ET.Element("ModelStructure")
    initial = []
    outputs = [v for v in variables if v.causality == "output"]
    if outputs:
        out_el = ET.SubElement(structure, "Outputs")
        for v in outputs:
            deps = " ".join(str(i) for i in sorted(index[d] for d in v.depends_on))
            attrib = {"index": str(index[v.name]), "dependencies": deps}
            if deps:
                attrib["dependenciesKind"] = " ".join("dependent" for _ in v.depends_on)
            ET.SubElement(out_el, "Unknown", attrib)
            initial.append(attrib)
    if states:
        der_el = ET.SubElement(structure, "Derivatives")
        for x in states:
            ET.SubElement(der_el, "Unknown", {"index": str(index[f"der({x})"])})
            initial.append({"index": str(index[f"der({x})"])})
    if initial:
        init_el = ET.SubElement(structure, "InitialUnknowns")
        for attrib in sorted(initial, key=lambda a: int(a["index"])):
            ET.SubElement(init_el, "Unknown", attrib)
    return structure
