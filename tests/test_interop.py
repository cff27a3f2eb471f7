"""Other tools with our FMUs and systems: fmpy's defaults, FMU-Manipulation-Toolbox's fmucontainer
on our exported .ssp, and a plain pythonfmu FMU whose own error text must reach the user."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import zipfile
from fractions import Fraction
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from fmu_driver import INTERESTING
from lxml import etree

from flexfmu import load_system, run_system
from flexfmu.master.run import execute
from flexfmu.packaging import builder
from flexfmu.ssp import NS
from flexfmu.ssp import ssd_writer as ssd
from flexfmu.ssp.export import export_ssp

PAPER_B = Path(__file__).parent.parent / "systems" / "paper_b" / "experiment1.ssd"


def _model_class(name: str) -> type:
    d = next(d for d in builder.find_definitions() if d.name == name)
    return builder._model_class(d)


@pytest.mark.parametrize("name", [d.name for d in builder.find_definitions()])
def test_every_fmu_runs_in_fmpy_with_its_own_defaults(project_fmus, name):
    """fmpy.simulate_fmu(fmu) with nothing else given: the DefaultExperiment sets the stop time and,
    for fixed-rate models, the step they are designed for (the UdpGateway runs against the session's
    `flexfmu device sensor`)."""
    model = _model_class(name)
    md = read_model_description(str(project_fmus[name]))
    assert float(md.defaultExperiment.stopTime) == model.default_stop_time
    if model.fixed_step is None:
        assert md.defaultExperiment.stepSize is None
    else:
        assert float(md.defaultExperiment.stepSize) == model.fixed_step
    start_values: dict = {}
    if name == "DcpGateway":  # it cannot run without its slave's description: its defaults say so at once
        with pytest.raises(Exception, match="Failed to exit initialization|failed"):
            fmpy.simulate_fmu(str(project_fmus[name]))
        start_values = {k: v for k, v in INTERESTING[name].items() if isinstance(v, str)}  # the session's slave
    result = fmpy.simulate_fmu(str(project_fmus[name]), start_values=start_values)
    assert result["time"][-1] == pytest.approx(model.default_stop_time)
    if model.fixed_step is not None:
        np.testing.assert_allclose(np.diff(result["time"]), model.fixed_step, rtol=1e-9)
    for output in result.dtype.names[1:]:
        assert np.all(np.isfinite(result[output].astype(float))), output


TWICE = """
import json, sys, fmpy
runs = []
for stop in (0.1, None):  # the second run goes on past where the first stopped: it imports more
    r = fmpy.simulate_fmu(sys.argv[1], stop_time=stop)
    runs.append([float(r[n][-1]) for n in r.dtype.names])
print(json.dumps(runs))
"""


@pytest.mark.parametrize("name", ["EspritIdentifier", "Sensor", "LqgController"])
def test_fmpy_can_simulate_an_fmu_twice_in_one_process(project_fmus, name):
    """fmpy.simulate_fmu unzips the FMU into a new folder and deletes it after the run. pythonfmu
    runs the entry module again at the next instantiation, in the dict of the module imported from
    the deleted folder: the second run failed ('no attribute ...'), and a module first imported then
    (ESPRIT's identifier, after the 2 s window fills) was not found. The second run must give what
    a run in a fresh process gives."""

    def run(script: str) -> list:
        done = subprocess.run(
            [sys.executable, "-c", script, str(project_fmus[name])], capture_output=True, text=True, timeout=300
        )
        assert done.returncode == 0, done.stderr[-2000:]
        return __import__("json").loads(done.stdout.splitlines()[-1])

    first, second = run(TWICE)
    alone = run(TWICE.replace("(0.1, None)", "(None,)"))[0]
    assert second == alone and first[0] == pytest.approx(0.1)


@pytest.fixture(scope="module")
def raising_fmu(tmp_path_factory) -> Path:
    """RaisingGain.fmu, built by pythonfmu's own builder from tests/plain_fmus/raising_gain.py."""
    from pythonfmu.builder import FmuBuilder

    out = tmp_path_factory.mktemp("plain_pythonfmu")
    return Path(FmuBuilder.build_FMU(Path(__file__).parent / "plain_fmus" / "raising_gain.py", dest=out))


def test_a_third_party_fmus_own_error_text_reaches_the_user(tmp_path, project_fmus, raising_fmu, capsys):
    from flexfmu.cli import main

    path = ssd.write(
        tmp_path / "raising.ssd",
        [
            ssd.component("command", project_fmus["Scenario"], "0.01", table="0 1; 1 1"),
            ssd.component("gain", raising_fmu, "0.01"),
        ],
        ["command.signal_1->gain.u"],
        stop=1.0,
    )
    result = run_system(path, check=False)
    assert result.failure.component == "gain" and result.failure.time == pytest.approx(0.5)
    assert "RuntimeError('deliberate failure at t=0.5')" in result.failure.message
    np.testing.assert_array_equal(result["gain.y"][1:50], 2.0)  # everything before the failure is kept
    assert main(["run", str(path)]) == 1
    err = capsys.readouterr().err
    assert (
        "FAILED: component 'gain' failed in fmi2DoStep at t=0.5 s with status Fatal: "
        "RuntimeError('deliberate failure at t=0.5')" in err
    )


# -- FMU-Manipulation-Toolbox: a container FMU built from our exported .ssp -----------------------------
def _container_ids(desc) -> dict[str, str]:
    """fmucontainer names an embedded FMU by its file name, lower case, with '-1', '-2', ... for the
    second and later components of one source (fmu_manipulation_toolbox.assembly.instance_name)."""
    seen: dict[str, int] = {}
    ids = {}
    for name, spec in desc.components.items():
        stem = spec.source.stem.lower()
        ids[name] = stem if stem not in seen else f"{stem}-{seen[stem]}"
        seen[stem] = seen.get(stem, 0) + 1
    return ids


def _assembled(ssp: Path, system: Path, step: float, stop: float, folder: Path):
    """fmucontainer's Assembly of the exported `ssp` into one FMU in `folder` (its unconnected
    parameters and outputs exposed): (container, our description of `system`, the container's
    names of our components). The container runs our bound values with no start values given:
    the export's FMU copies start from them (flexfmu/ssp/start_values.py)."""
    from fmu_manipulation_toolbox.assembly import Assembly

    assembly = Assembly(str(ssp), default_step_size=step, fmu_directory=folder)
    assembly.root.auto_parameter = assembly.root.auto_output = True
    assembly.make_fmu()
    desc = load_system(system, stop_time=stop)
    return folder / ssp.with_suffix(".fmu").name, desc, _container_ids(load_system(ssp))


@pytest.fixture(scope="module")
def exported_paper_b(tmp_path_factory, project_fmus) -> Path:
    return export_ssp(PAPER_B, tmp_path_factory.mktemp("ssp") / "experiment1.ssp")


def test_fmucontainer_container_runs_like_our_master(exported_paper_b, tmp_path):
    """fmucontainer 2.0 reads an SSP's Components and Connections, not its ParameterBindings (the
    export's FMU copies start from the bound values), and exposes no unconnected output of an SSP's
    components: its auto_parameter and auto_output options expose them. It steps every FMU with the
    inputs of the previous step (Jacobi): run so, our master agrees to floating-point order; with our
    default Gauss-Seidel coupling the angles differ by up to a millimetre-radian, because the
    motor-arm loop closes one step later."""
    ssp = tmp_path / exported_paper_b.name
    ssp.write_bytes(exported_paper_b.read_bytes())
    container, desc, ids = _assembled(ssp, PAPER_B, 0.002, 2.0, tmp_path)
    parameters = {
        v.name: v.start for v in read_model_description(str(container)).modelVariables if v.causality == "parameter"
    }
    arm, motor = ids["arm"], ids["motor"]
    assert (
        float(parameters[f"{arm}.tip_mass"]) == 1.69 and float(parameters[f"{ids['strain_gauge']}.noise_std"]) == 0.05
    )
    theirs = fmpy.simulate_fmu(
        str(container),
        stop_time=2.0,
        output_interval=0.002,
        output=[f"{motor}.motor_angle", f"{arm}.coupling_torque", "tip_angle", "mass_estimate"],
    )
    jacobi = execute(dataclasses.replace(desc, algorithm="jacobi"))
    ours = run_system(desc)
    np.testing.assert_allclose(theirs["time"], jacobi.time, atol=1e-12)
    for their_name, our_name in [
        (f"{motor}.motor_angle", "motor.motor_angle"),
        (f"{arm}.coupling_torque", "arm.coupling_torque"),
        ("tip_angle", "arm.tip_angle"),
        ("mass_estimate", "algebraic.mass_estimate"),
    ]:
        np.testing.assert_allclose(theirs[their_name], jacobi[our_name], rtol=0, atol=1e-9, err_msg=our_name)
    for their_name, our_name in [(f"{motor}.motor_angle", "motor.motor_angle"), ("tip_angle", "arm.tip_angle")]:
        gap = np.abs(theirs[their_name] - ours[our_name]).max()
        assert 1e-6 < gap < 1e-3, (our_name, gap)  # the coupling schemes differ, not the models
    assert abs(jacobi["algebraic.mass_estimate"][-1] - 1.69) < 0.02


def test_exported_archive_declares_every_connector_and_unit(exported_paper_b):
    """What SSP tools resolve connections and bindings through: a declared connector of the element,
    and a unit defined in ssd:Units for every unit a connector names."""
    with zipfile.ZipFile(exported_paper_b) as z:
        root = etree.fromstring(z.read("SystemStructure.ssd"))
    declared = {
        (c.getparent().getparent().get("name"), c.get("name"))
        for c in root.iterfind(".//ssd:Component/ssd:Connectors/ssd:Connector", NS)
    }
    for cn in root.iterfind(".//ssd:Connection", NS):
        assert (cn.get("startElement"), cn.get("startConnector")) in declared
        assert (cn.get("endElement"), cn.get("endConnector")) in declared
    assert ("arm", "tip_mass") in declared and ("strain_gauge", "noise_std") in declared
    units = {u.get("name") for u in root.iterfind("ssd:Units/ssc:Unit", NS)}
    named = {r.get("unit") for r in root.iterfind(".//ssd:Connector/ssc:Real", NS) if r.get("unit")}
    assert named and named <= units
    kinds = {(c.get("name"), c.get("kind")) for c in root.iterfind(".//ssd:Component[@name='arm']//ssd:Connector", NS)}
    assert ("tip_mass", "parameter") in kinds and ("motor_angle", "input") in kinds
    assert ("coupling_torque", "output") in kinds


FILTER_BANK_DROP = Path(__file__).parent.parent / "systems" / "paper_a" / "adaptive_drop_filter_bank.ssd"


def test_fmucontainer_runs_the_filter_bank_drop_like_our_master(tmp_path, project_fmus):
    """Paper A's drop with the filter bank, exported and assembled by fmucontainer into one FMU
    (every FMU stepped at 1/60 s with the previous step's inputs), run by fmpy: the supervisor
    identifies the pendulum at the same instant and the same frequency as our master run with
    Jacobi coupling at that step."""
    ssp = export_ssp(FILTER_BANK_DROP, tmp_path / "adaptive_drop_filter_bank.ssp")
    container, desc, ids = _assembled(ssp, FILTER_BANK_DROP, 1 / 60, 4.0, tmp_path)
    # the container exposes the outputs its links carry: the supervisor's length (to the controller)
    length = f"{ids['supervisor']}.pendulum_length_estimate"
    theirs = fmpy.simulate_fmu(str(container), stop_time=4.0, output_interval=1 / 60, output=[length])
    every = Fraction(1, 60)  # as the container steps them: every FMU at 1/60 s
    ours = execute(
        dataclasses.replace(
            desc,
            algorithm="jacobi",
            base_step=every,
            components={name: dataclasses.replace(spec, step=every) for name, spec in desc.components.items()},
        )
    )
    adapted_theirs = theirs["time"][np.argmax(theirs[length] > 0)]
    adapted_ours = ours.time[np.argmax(ours["supervisor.pendulum_length_estimate"] > 0)]
    # as shipped the supervisor finds the let-go (2.2 s) in the data, and adapts 1.3 s after its start
    assert adapted_theirs == pytest.approx(adapted_ours, abs=1e-9) and 2.2 + 1.3 < adapted_ours <= 2.2 + 1.5
    assert theirs[length][-1] == pytest.approx(ours["supervisor.pendulum_length_estimate"][-1], rel=1e-9)
    assert math.sqrt(9.81 / theirs[length][-1]) / (2 * math.pi) == pytest.approx(2.0, rel=0.03)
