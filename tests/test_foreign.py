"""Swapping a component for another tool's FMU: a C sensor built here from the FMI 2.0 headers."""

from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from flexfmu import run_system
from flexfmu.ssp import ssd_writer as ssd

VARIABLES = [  # name, causality, variability, start, value reference in foreign_sensor.c
    ("sample_period", "parameter", "fixed", "0", 0),
    ("delay", "parameter", "fixed", "0", 1),
    ("gain", "parameter", "fixed", "1", 2),
    ("offset", "parameter", "fixed", "0", 3),
    ("quantization", "parameter", "fixed", "0", 4),
    ("saturation_min", "parameter", "fixed", "-1e12", 5),
    ("saturation_max", "parameter", "fixed", "1e12", 6),
    ("true_value", "input", "continuous", "0", 7),
    ("measured_value", "output", "continuous", None, 8),
]


def model_description(step_size: float | None = None) -> str:
    rows = []
    for name, causality, variability, start, vr in VARIABLES:
        start_attr = f' start="{start}"' if start is not None else ""
        rows.append(
            f'<ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}" '
            f'variability="{variability}"><Real{start_attr}/></ScalarVariable>'
        )
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="ForeignSensor" guid="{{7b1f5b54-0000-4000-8000-000000000001}}"
    generationTool="hand-written C" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="foreign_sensor" canHandleVariableCommunicationStepSize="true"/>
  {"" if step_size is None else f'<DefaultExperiment stepSize="{step_size!r}"/>'}
  <ModelVariables>{"".join(rows)}</ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="9" dependencies="8" dependenciesKind="dependent"/></Outputs>
    <InitialUnknowns><Unknown index="9" dependencies="8" dependenciesKind="dependent"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


@pytest.fixture(scope="module")
def foreign_binary(tmp_path_factory) -> Path:
    binary = tmp_path_factory.mktemp("foreign") / "foreign_sensor.so"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(
        [
            "gcc",
            "-shared",
            "-fPIC",
            "-O2",
            "-Wall",
            "-Wno-unused-parameter",
            f"-I{headers}",
            "-o",
            str(binary),
            str(Path(__file__).parent / "c" / "foreign_sensor.c"),
            "-lm",
        ],
        check=True,
    )
    return binary


def package(binary: Path, fmu: Path, step_size: float | None = None) -> Path:
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", model_description(step_size))
        z.write(binary, "binaries/linux64/foreign_sensor.so")
    return fmu


@pytest.fixture(scope="module")
def foreign_fmu(foreign_binary) -> Path:
    return package(foreign_binary, foreign_binary.parent / "ForeignSensor.fmu")


def system(tmp_path: Path, fmus: dict, sensor_fmu: Path, name: str) -> Path:
    vision = dict(sample_period=1 / 60, delay=0.03, quantization=0.001, offset=0.0005)
    return ssd.write(
        tmp_path / f"{name}.ssd",
        [
            ssd.component(
                "command",
                fmus["Scenario"],
                "0.002",
                table="0 0; 0.5 0; 0.5 0.3; 1.5 0.3; 2.5 -0.1",
                interpolation="linear",
            ),
            ssd.component("vision", sensor_fmu, "0.002", **vision),
            ssd.component("encoder", sensor_fmu, "1/60", quantization=0.01),
        ],
        ["command.signal_1->vision.true_value", "command.signal_1->encoder.true_value"],
        stop=3.0,
    )


def test_foreign_fmu_is_standard_clean(foreign_fmu):
    assert validate_fmu(str(foreign_fmu)) == []


def test_foreign_sensor_gives_the_same_signals(tmp_path, project_fmus, foreign_fmu):
    ours = run_system(system(tmp_path, project_fmus, project_fmus["Sensor"], "ours"))
    theirs = run_system(system(tmp_path, project_fmus, foreign_fmu, "theirs"))
    np.testing.assert_array_equal(ours.time, theirs.time)
    for name in ("vision.measured_value", "encoder.measured_value", "command.signal_1"):
        np.testing.assert_array_equal(ours[name], theirs[name], err_msg=name)
    assert np.ptp(ours["vision.measured_value"]) > 0.3  # the signals do move


# -- a third-party FMU spliced into a system file with standard SSP only (no flexfmu annotation) --------
SENSOR_CHAIN = Path(__file__).parent.parent / "systems" / "demo" / "sensor_chain.ssd"
SPLICE = """      <ssd:Component name="foreign" source="{source}">
        <ssd:Connectors>
          <ssd:Connector name="gain" kind="parameter"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="true_value" kind="input"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="foreign">
                <ssv:Parameters><ssv:Parameter name="gain"><ssv:Real value="2"/></ssv:Parameter></ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>"""
CONNECTION = """      <ssd:Connection startElement="command" startConnector="signal_1" endElement="foreign" endConnector="true_value"/>
    </ssd:Connections>"""


def spliced_sensor_chain(tmp_path: Path, fmu: Path | None) -> Path:
    """systems/demo/sensor_chain.ssd, its sources made absolute, with `fmu` added as a component
    that carries no flexfmu annotation (or unchanged when `fmu` is None)."""
    text = SENSOR_CHAIN.read_text()
    text = text.replace('source="../../build/', f'source="{SENSOR_CHAIN.parent.parent.parent}/build/')
    text = text.replace('source="vision.ssv"', f'source="{SENSOR_CHAIN.parent}/vision.ssv"')
    if fmu is not None:
        text = text.replace("    </ssd:Elements>", SPLICE.format(source=fmu.as_uri()))
        text = text.replace("    </ssd:Connections>", CONNECTION)
    path = tmp_path / ("spliced.ssd" if fmu else "original.ssd")
    path.write_text(text)
    return path


@pytest.mark.parametrize("declared_step", [None, 0.002])
def test_third_party_fmu_needs_no_flexfmu_annotation(tmp_path, project_fmus, foreign_binary, caplog, declared_step):
    """Without fx:Stepping the component steps at the FMU's DefaultExperiment stepSize, or, where it
    declares none, at the system's base step (1/1500 s: the fastest rate the others need), and the
    master says which at info level. The rest of the system runs bit for bit as without it."""
    from fractions import Fraction

    from flexfmu import load_system

    fmu = package(foreign_binary, tmp_path / "Foreign.fmu", declared_step)
    spliced = spliced_sensor_chain(tmp_path, fmu)
    with caplog.at_level("INFO", logger="flexfmu"):
        desc = load_system(spliced)
    expected = Fraction(1, 1500) if declared_step is None else Fraction(1, 500)
    assert desc.components["foreign"].step == expected
    said = (
        "steps with the system's base step 1/1500 s"
        if declared_step is None
        else "steps with the DefaultExperiment stepSize of Foreign.fmu, 0.002 s"
    )
    assert any(said in r.getMessage() for r in caplog.records), [r.getMessage() for r in caplog.records]
    original = run_system(spliced_sensor_chain(tmp_path, None))
    theirs = run_system(desc)
    # rows are recorded at every tick at which a component steps: compare on the original's rows
    rows = np.isin(theirs.time, original.time)
    np.testing.assert_array_equal(theirs.time[rows], original.time)
    assert set(original.signals) == set(theirs.signals) - {"foreign.measured_value"}
    for name in original.signals:
        np.testing.assert_array_equal(original[name], theirs[name][rows], err_msg=name)
    np.testing.assert_array_equal(theirs["foreign.measured_value"], 2 * theirs["command.signal_1"])
    assert np.ptp(theirs["foreign.measured_value"]) > 0.5


# -- a standard-only system whose FMU declares no step: --step ---------------------------------------------
def _standard_only(tmp_path: Path, fmu: Path) -> Path:
    """One foreign FMU with no DefaultExperiment stepSize, in an SSD with no flexfmu annotation."""
    path = tmp_path / "alone.ssd"
    path.write_text(
        ssd.HEAD.format(name="alone")
        + f"""    <ssd:Elements>
      <ssd:Component name="sensor" source="{fmu}">
        <ssd:Connectors><ssd:Connector name="measured_value" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="1.0"/>
</ssd:SystemStructureDescription>
"""
    )
    return path


@pytest.mark.integration
def test_a_system_that_names_no_step_runs_with_the_step_option(tmp_path, foreign_fmu, capsys):
    from flexfmu.cli import main

    path = _standard_only(tmp_path, foreign_fmu)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "no communication step" in err and "Fix: run with --step H" in err
    csv = tmp_path / "alone.csv"
    assert main(["run", str(path), "--step", "1/100", "--output", str(csv)]) == 0
    times = [float(line.split(",")[0]) for line in csv.read_text().splitlines()[1:] if not line.startswith("#")]
    assert len(times) == 101 and times[1] == pytest.approx(0.01)


@pytest.mark.parametrize("bad", ["inf", "nan", "0", "-0.01", "1/0", "fast"])
def test_a_step_option_that_is_no_positive_finite_step_is_refused(tmp_path, foreign_fmu, capsys, bad):
    from flexfmu.cli import main

    with pytest.raises(SystemExit) as info:
        main(["run", str(_standard_only(tmp_path, foreign_fmu)), f"--step={bad}"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "argument --step" in err and "give a positive step in s, such as 0.002 or 1/300" in err


def test_an_export_with_the_step_option_writes_the_step_it_took(tmp_path, foreign_fmu):
    from fractions import Fraction

    from flexfmu import load_system
    from flexfmu.ssp.export import export_ssp

    archive = export_ssp(_standard_only(tmp_path, foreign_fmu), tmp_path / "alone.ssp", step=Fraction(1, 50))
    assert load_system(archive).components["sensor"].step == Fraction(1, 50)  # no --step needed any more


def test_an_export_names_each_bound_value_only_its_binding_carries(tmp_path, project_fmus, foreign_fmu, caplog):
    """Our FMUs' copies in an export start from their bound values; a foreign FMU's code does not
    read its XML's start values, so a tool that reads no ParameterBindings would run its defaults:
    the export says so, parameter by parameter."""
    import logging
    import zipfile as zf

    from flexfmu.ssp.export import export_ssp

    with caplog.at_level(logging.WARNING, logger="flexfmu"):
        archive = export_ssp(system(tmp_path, project_fmus, foreign_fmu, "mixed"), tmp_path / "mixed.ssp")
    lost = [r.getMessage() for r in caplog.records if "was not built by flexfmu" in r.getMessage()]
    assert any("vision.delay = 0.03: ForeignSensor.fmu was not built by flexfmu" in m for m in lost)
    assert any("encoder.quantization = 0.01" in m for m in lost) and len(lost) == 5
    assert "kept in the ParameterBinding only" in lost[0]
    with zf.ZipFile(archive) as z:
        names = set(z.namelist())
    assert "resources/Scenario_command.fmu" in names and "resources/ForeignSensor.fmu" in names
