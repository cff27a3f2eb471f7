"""The FMI 3.0 modelDescription.xml of a model, written from its declarations (`flexfmu build --fmi 3`).

- Every declared variable, in declaration order from value reference 0 (the references of the
  model's slave, as in the FMI 2.0 build): Float64, Int32, Boolean or String, with its unit,
  description and start value (a String's as a <Start> child). Outputs are `initial="calculated"`,
  so they carry no start. Then `time`, the independent variable FMI 3.0 requires.
- With `event_mode` (as `flexfmu build --fmi 3` writes it; flexfmu/fmi/fmi3.py serves it), a sampled model
  (`Model.sampled`) has hasEventMode and a time-based periodic input Clock, `sample_clock`, at its
  sample period: `intervalVariability="fixed"` when the period is its `sample_time` parameter
  (the importer asks fmi3GetIntervalDecimal after initialization), else `constant` with the
  `fixed_step` as intervalDecimal. Its inputs and outputs are discrete and name that clock.
- LogCategories: the runtime's, one per message status and logInfo (LOG_CATEGORIES).
- ModelStructure: each output with the inputs it depends on directly, and a clocked one also with
  its clock; every output that no clock samples as an initial unknown (no dependencies listed: it
  may depend on every parameter).
- DefaultExperiment and UnitDefinitions as in the FMI 2.0 build.

fmpy (0.3.32) has an FMI 3.0 writer, but it writes no Clock variables and no `clocks` attribute,
so this module writes the XML; fmpy's reader validates it against the FMI 3.0 schema.
"""

from __future__ import annotations

import uuid
import xml.etree.ElementTree as ET
from xml.dom.minidom import parseString

from ..model import Model
from ..variables import UNITS, Variable

FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
CLOCK_NAME = "sample_clock"
# The categories of the runtime's messages (flexfmu/packaging/runtime3.c logs each with the one of
# its status): the status ones are on from instantiation, logInfo with loggingOn; each is switched
# by fmi3SetDebugLogging. runtime3.c's CATEGORY list holds the same names in this order.
LOG_CATEGORIES = {
    "logStatusWarning": "Warnings: the call succeeded, with something to say (a held input, a passed tick)",
    "logStatusDiscard": "A step the model refused (the call returns fmi3Discard)",
    "logStatusError": "Errors: the call failed, with the model's exception, the call and the time",
    "logStatusFatal": "Fatal errors: the instance cannot go on",
    "logInfo": "The model's own informational messages, with debug logging on",
}


def instantiation_token(build_key: str) -> str:
    """The FMU's instantiationToken: a UUID derived from its build key, so that the same sources
    give the same token and any change a new one."""
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"flexfmu:{build_key}")) + "}"


def model_description(
    model_class: type[Model], model_identifier: str, description: str, token: str, event_mode: bool = False
) -> bytes:
    """The modelDescription.xml (UTF-8) of an FMI 3.0 co-simulation FMU of `model_class`."""
    variables = model_class.variables
    refs = {v.name: i for i, v in enumerate(variables)}
    time_ref = len(variables)
    clock_ref = time_ref + 1 if event_mode and model_class.sampled else None
    root = ET.Element(
        "fmiModelDescription",
        fmiVersion="3.0",
        modelName=model_identifier,
        instantiationToken=token,
        description=description,
        generationTool="flexfmu",
        variableNamingConvention="flat",
    )
    ET.SubElement(
        root,
        "CoSimulation",
        modelIdentifier=model_identifier,
        canHandleVariableCommunicationStepSize="true",
        canGetAndSetFMUState="true" if model_class.can_save_state else "false",
        canSerializeFMUState="true" if model_class.can_save_state else "false",
        hasEventMode="true" if clock_ref is not None else "false",
    )
    _unit_definitions(root, variables)
    categories = ET.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES.items():
        ET.SubElement(categories, "Category", name=name, description=text)
    experiment = ET.SubElement(
        root, "DefaultExperiment", startTime="0", stopTime=repr(float(model_class.default_stop_time))
    )
    if model_class.fixed_step is not None:
        experiment.set("stepSize", repr(float(model_class.fixed_step)))
    listed = ET.SubElement(root, "ModelVariables")
    for v in variables:
        _variable(listed, v, refs[v.name], clock_ref if v.causality != "parameter" else None)
    ET.SubElement(  # FMI 3.0 requires the independent variable
        listed,
        "Float64",
        name="time",
        valueReference=str(time_ref),
        description="Simulation time",
        causality="independent",
        variability="continuous",
        unit="s",
    )
    if clock_ref is not None:
        _clock(listed, model_class, clock_ref)
    _model_structure(root, variables, refs, clock_ref)
    return parseString(ET.tostring(root, encoding="unicode")).toprettyxml(indent="  ", encoding="UTF-8")


def _literal(value: float | int | bool | str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _variable(parent: ET.Element, v: Variable, ref: int, clock_ref: int | None) -> None:
    attrib = {"name": v.name, "valueReference": str(ref), "description": v.description, "causality": v.causality}
    if v.causality == "parameter":
        attrib["variability"] = v.variability
    elif clock_ref is not None or v.type_name != "Real":
        attrib["variability"] = "discrete"
    if clock_ref is not None:
        attrib["clocks"] = str(clock_ref)
    if v.type_name == "Real" and v.unit:
        attrib["unit"] = v.unit
    if v.causality == "output":
        attrib["initial"] = "calculated"
    elif v.type_name != "String":
        attrib["start"] = _literal(v.start)
    element = ET.SubElement(parent, FMI3_TYPES[v.type_name], attrib)
    if v.causality != "output" and v.type_name == "String":
        ET.SubElement(element, "Start", value=str(v.start))


def _clock(parent: ET.Element, model_class: type[Model], ref: int) -> None:
    attrib = {
        "name": CLOCK_NAME,
        "valueReference": str(ref),
        "description": "The model's sample instants: it samples its inputs and updates its outputs at each tick",
        "causality": "input",
        "variability": "discrete",
    }
    if any(v.name == "sample_time" for v in model_class.variables):
        attrib["intervalVariability"] = "fixed"  # the sample_time parameter's value, after initialization
    else:
        attrib["intervalVariability"] = "constant"
        attrib["intervalDecimal"] = repr(float(model_class.fixed_step or 0.0))
    ET.SubElement(parent, "Clock", attrib)


def _unit_definitions(root: ET.Element, variables: tuple[Variable, ...]) -> None:
    used = sorted({"s"} | {v.unit for v in variables if v.unit and v.type_name == "Real"})  # "s": time's
    units = ET.SubElement(root, "UnitDefinitions")
    for name in used:
        unit = ET.SubElement(units, "Unit", name=name)
        ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in UNITS[name].items()})


def _model_structure(
    root: ET.Element, variables: tuple[Variable, ...], refs: dict[str, int], clock_ref: int | None
) -> None:
    """Each output with what it depends on directly: its inputs, and a clocked output also its
    clock (FMI 3.0 lists the dependencies of clocked variables on their clocks too)."""
    structure = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in variables if v.causality == "output"]
    for v in outputs:
        depends = [refs[d] for d in v.depends_on] + ([] if clock_ref is None else [clock_ref])
        attrib = {"valueReference": str(refs[v.name]), "dependencies": " ".join(map(str, depends))}
        if depends:
            attrib["dependenciesKind"] = " ".join("dependent" for _ in depends)
        ET.SubElement(structure, "Output", attrib)
    for v in [] if clock_ref is not None else outputs:  # a clocked output has a value at its clock's ticks only
        ET.SubElement(structure, "InitialUnknown", valueReference=str(refs[v.name]))
