"""Swapping a component for another tool's FMU: a C sensor built here from the FMI 2.0 headers."""
from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from flexfmu.master import ssd_writer as ssd
from flexfmu import run_system

VARIABLES = [  # name, causality, variability, start, value reference in foreign_sensor.c
    ("sample_period", "parameter", "fixed", "0", 0), ("delay", "parameter", "fixed", "0", 1),
    ("gain", "parameter", "fixed", "1", 2), ("offset", "parameter", "fixed", "0", 3),
    ("quantization", "parameter", "fixed", "0", 4), ("saturation_min", "parameter", "fixed", "-1e12", 5),
    ("saturation_max", "parameter", "fixed", "1e12", 6), ("true_value", "input", "continuous", "0", 7),
    ("measured_value", "output", "continuous", None, 8),
]


def model_description() -> str:
    rows = []
    for name, causality, variability, start, vr in VARIABLES:
        start_attr = f' start="{start}"' if start is not None else ""
        rows.append(f'<ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}" '
                    f'variability="{variability}"><Real{start_attr}/></ScalarVariable>')
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="ForeignSensor" guid="{{7b1f5b54-0000-4000-8000-000000000001}}"
    generationTool="hand-written C" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="foreign_sensor" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>{''.join(rows)}</ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="9" dependencies="8" dependenciesKind="dependent"/></Outputs>
    <InitialUnknowns><Unknown index="9" dependencies="8" dependenciesKind="dependent"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


@pytest.fixture(scope="module")
def foreign_fmu(tmp_path_factory) -> Path:
    work = tmp_path_factory.mktemp("foreign")
    binary = work / "foreign_sensor.so"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-Wall", "-Wno-unused-parameter", f"-I{headers}", "-o",
                    str(binary), str(Path(__file__).parent / "c" / "foreign_sensor.c"), "-lm"], check=True)
    fmu = work / "ForeignSensor.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", model_description())
        z.write(binary, "binaries/linux64/foreign_sensor.so")
    return fmu


def system(tmp_path: Path, fmus: dict, sensor_fmu: Path, name: str) -> Path:
    vision = dict(sample_period=1 / 60, delay=0.03, quantization=0.001, offset=0.0005)
    return ssd.write(tmp_path / f"{name}.ssd", [
        ssd.component("command", fmus["Scenario"], "0.002", table="0 0; 0.5 0; 0.5 0.3; 1.5 0.3; 2.5 -0.1",
                      interpolation="linear"),
        ssd.component("vision", sensor_fmu, "0.002", **vision),
        ssd.component("encoder", sensor_fmu, "1/60", quantization=0.01),
    ], ["command.signal_1->vision.true_value", "command.signal_1->encoder.true_value"], stop=3.0)


def test_foreign_fmu_is_standard_clean(foreign_fmu):
    assert validate_fmu(str(foreign_fmu)) == []


def test_foreign_sensor_gives_the_same_signals(tmp_path, project_fmus, foreign_fmu):
    ours = run_system(system(tmp_path, project_fmus, project_fmus["Sensor"], "ours"))
    theirs = run_system(system(tmp_path, project_fmus, foreign_fmu, "theirs"))
    np.testing.assert_array_equal(ours.time, theirs.time)
    for name in ("vision.measured_value", "encoder.measured_value", "command.signal_1"):
        np.testing.assert_array_equal(ours[name], theirs[name], err_msg=name)
    assert np.ptp(ours["vision.measured_value"]) > 0.3  # the signals do move
