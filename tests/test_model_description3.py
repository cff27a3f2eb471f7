"""The FMI 3.0 modelDescription.xml of every flexfmu model (flexfmu/packaging/model_description3.py),
validated by fmpy against the FMI 3.0 schema and by fmpy's own checks."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_model_description

from flexfmu.packaging import builder
from flexfmu.packaging.model_description3 import CLOCK_NAME, instantiation_token, model_description

DEFINITIONS = {d.name: d for d in builder.find_definitions()}


def written(tmp_path, name: str, event_mode: bool = False) -> tuple[bytes, type]:
    model_class = builder._model_class(DEFINITIONS[name])
    token = instantiation_token(f"key-of-{name}")
    xml = model_description(model_class, name, f"{name} as FMI 3.0", token, event_mode=event_mode)
    (tmp_path / "modelDescription.xml").write_bytes(xml)
    return xml, model_class


@pytest.mark.parametrize("event_mode", [False, True], ids=["no event mode", "event mode"])
@pytest.mark.parametrize("name", sorted(DEFINITIONS))
def test_every_model_s_fmi3_description_passes_the_schema_and_fmpy_s_checks(tmp_path, name, event_mode):
    xml, model_class = written(tmp_path, name, event_mode)
    md = read_model_description(str(tmp_path / "modelDescription.xml"), validate=True)  # the FMI 3.0 XSD
    assert validate_model_description(md, validate_variable_names=True, validate_model_structure=True) == []
    assert md.fmiVersion == "3.0" and md.coSimulation.modelIdentifier == name
    declared = {v.name: v for v in model_class.variables}
    read = {v.name: v for v in md.modelVariables}
    assert set(read) == {"time", *declared} | ({CLOCK_NAME} if event_mode and model_class.sampled else set())
    assert [read[v.name].valueReference for v in model_class.variables] == list(range(len(declared)))  # the slave's
    for v in declared.values():
        assert read[v.name].causality == v.causality and read[v.name].description == v.description
        assert (read[v.name].unit or "") == (v.unit if v.type_name == "Real" else "")
    outputs = [v for v in md.outputs]
    assert [o.variable.name for o in outputs] == [v.name for v in model_class.variables if v.causality == "output"]
    for o in outputs:  # a clocked output depends on its clock too (FMI 3.0 lists every dependency)
        clocks = [c.name for c in (read[o.variable.name].clocks or [])]
        assert clocks in ([], [CLOCK_NAME]) and (not clocks or (event_mode and model_class.sampled))
        assert sorted(d.name for d in o.dependencies) == sorted([*declared[o.variable.name].depends_on, *clocks])


def test_a_sampled_model_declares_its_clock_and_clocks_its_inputs_and_outputs(tmp_path):
    # sampled at its fixed_step, 1/60 s, with no sample_time parameter
    xml, _ = written(tmp_path, "LqgController", event_mode=True)
    root = ET.fromstring(xml)
    clock = root.find(f"ModelVariables/Clock[@name='{CLOCK_NAME}']")
    assert clock is not None and clock.get("causality") == "input"
    assert clock.get("intervalVariability") == "constant" and float(clock.get("intervalDecimal")) == 1 / 60
    assert root.find("CoSimulation").get("hasEventMode") == "true"
    clocked = [e for e in root.find("ModelVariables") if e.get("clocks") == clock.get("valueReference")]
    assert {e.get("causality") for e in clocked} == {"input", "output"}
    assert all(e.get("variability") == "discrete" for e in clocked)
    parameters = [e for e in root.find("ModelVariables") if e.get("causality") == "parameter"]
    assert parameters and all(e.get("clocks") is None for e in parameters)


def test_a_model_sampled_at_its_sample_time_parameter_has_a_fixed_clock(tmp_path):
    xml, _ = written(tmp_path, "AlgebraicMassIdentifier", event_mode=True)
    clock = ET.fromstring(xml).find(f"ModelVariables/Clock[@name='{CLOCK_NAME}']")
    assert clock.get("intervalVariability") == "fixed" and clock.get("intervalDecimal") is None


@pytest.mark.parametrize("name, event_mode", [("Sensor", True), ("LqgController", False)])
def test_an_unsampled_model_or_one_without_event_mode_has_no_clock(tmp_path, name, event_mode):
    xml, _ = written(tmp_path, name, event_mode)
    root = ET.fromstring(xml)
    assert root.find("ModelVariables/Clock") is None and root.find("CoSimulation").get("hasEventMode") == "false"
    assert not [e for e in root.find("ModelVariables") if e.get("clocks")]


def test_a_string_parameter_s_start_is_its_start_element(tmp_path):
    xml, model_class = written(tmp_path, "Scenario")
    strings = [v for v in model_class.variables if v.type_name == "String" and v.causality != "output"]
    assert strings  # Scenario's table
    root = ET.fromstring(xml)
    for v in strings:
        element = root.find(f"ModelVariables/String[@name='{v.name}']")
        assert element.get("start") is None and element.find("Start").get("value") == v.start


def test_the_instantiation_token_follows_the_build_key():
    assert instantiation_token("a") == instantiation_token("a") != instantiation_token("b")
    assert instantiation_token("a").startswith("{") and len(instantiation_token("a")) == 38
