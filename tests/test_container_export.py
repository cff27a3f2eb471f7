"""`flexfmu export --fmu`: a whole single-rate system as one FMI 2.0 or 3.0 FMU (fmpy's container_fmu)."""

from __future__ import annotations

import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from test_c_host import STEPS, reference, run_in_c

from flexfmu import run_system
from flexfmu.cli import main
from flexfmu.importer.errors import InputError
from flexfmu.ssp import ssd_writer as ssd
from flexfmu.ssp.container_export import export_fmu

SYSTEMS = Path(__file__).parent.parent / "systems"
PAPER_B = SYSTEMS / "paper_b" / "experiment1.ssd"


@pytest.fixture(scope="module")
def paper_b_fmu(tmp_path_factory, project_fmus) -> Path:
    return export_fmu(PAPER_B, tmp_path_factory.mktemp("container") / "experiment1.fmu")


def test_container_is_standard_clean_and_runs_like_the_master(paper_b_fmu):
    assert validate_fmu(str(paper_b_fmu)) == []
    container = fmpy.simulate_fmu(str(paper_b_fmu), stop_time=2.0, output_interval=0.002)
    master = run_system(PAPER_B, stop_time=2.0)
    np.testing.assert_allclose(container["time"], master.time, atol=1e-12)
    names = container.dtype.names[1:]
    assert "algebraic.mass_estimate" in names and "arm.tip_angle" in names
    for name in names:  # measured over 5 s: 3.3e-12 at most (floating-point order), signals up to 240
        np.testing.assert_allclose(container[name], master[name], rtol=0, atol=1e-9, err_msg=name)
    assert np.ptp(master["algebraic.mass_estimate"]) > 0.5  # the identifier does move


@pytest.mark.parametrize("host", ["bare", "ordinary", "hostile"])
def test_container_runs_in_the_c_host(c_importer, paper_b_fmu, host_environments, host):
    done = run_in_c(c_importer, paper_b_fmu, {}, 0.002, *host_environments[host])
    assert done.returncode == 0, done.stderr
    rows = np.array([[float(x) for x in line.split(",")] for line in done.stdout.split()])
    assert rows.shape[0] == STEPS + 1
    np.testing.assert_allclose(rows, np.array(reference(paper_b_fmu, {}, 0.002)), atol=1e-12)


def test_multi_rate_system_is_refused_and_nothing_written(tmp_path, project_fmus):
    out = tmp_path / "step_rigid.fmu"
    with pytest.raises(
        InputError,
        match=r"step_rigid.ssd: Stepping: components step at different rates .*"
        r"Fix: give every component the same stepSize, or export with --ssp",
    ):
        export_fmu(SYSTEMS / "paper_a" / "step_rigid.ssd", out)
    assert not out.exists() and not list(tmp_path.iterdir())


def test_unknown_output_is_named(tmp_path, project_fmus):
    with pytest.raises(InputError, match=r"output 'arm.no_such': no such component variable"):
        export_fmu(PAPER_B, tmp_path / "e1.fmu", outputs=["arm.no_such"])


def test_export_fmu_command_with_chosen_outputs(tmp_path, project_fmus, capsys):
    out = tmp_path / "e1.fmu"
    assert (
        main(
            [
                "export",
                str(PAPER_B),
                "--fmu",
                str(out),
                "--output",
                "arm.tip_angle",
                "--output",
                "algebraic.mass_estimate",
            ]
        )
        == 0
    )
    assert f"wrote {out}" in capsys.readouterr().out
    md = read_model_description(str(out))
    assert [v.name for v in md.modelVariables if v.causality == "output"] == [
        "arm.tip_angle",
        "algebraic.mass_estimate",
    ]
    assert any(v.causality == "parameter" and v.name.startswith("encoder.") for v in md.modelVariables)


def test_container_parameters_reach_the_nested_fmus(paper_b_fmu):
    heavier = fmpy.simulate_fmu(
        str(paper_b_fmu), stop_time=1.0, output_interval=0.002, start_values={"arm.tip_mass": 2.5}
    )
    master = run_system(PAPER_B, stop_time=1.0, parameters={"arm.tip_mass": 2.5})
    np.testing.assert_allclose(heavier["arm.actual_tip_mass"], 2.5)
    np.testing.assert_allclose(heavier["algebraic.mass_estimate"], master["algebraic.mass_estimate"], atol=1e-9)


def sensor_only(tmp_path: Path, fmus: dict) -> Path:
    return ssd.write(
        tmp_path / "vision.ssd",
        [ssd.component("vision", fmus["Sensor"], "0.002", delay=0.03, sample_period=0.01, quantization=0.001)],
        stop=1.0,
    )


def test_exposed_input_drives_the_nested_component(tmp_path, project_fmus):
    out = export_fmu(
        sensor_only(tmp_path, project_fmus), tmp_path / "vision.fmu", ["vision.measured_value"], ["vision.true_value"]
    )
    assert validate_fmu(str(out)) == []
    signal = np.array(
        [(0.0, 0.0), (0.3, 0.0), (0.3, 0.5), (1.0, 0.5)], dtype=[("time", float), ("vision.true_value", float)]
    )
    container = fmpy.simulate_fmu(str(out), stop_time=1.0, output_interval=0.002, input=signal)
    alone = fmpy.simulate_fmu(
        str(project_fmus["Sensor"]),
        stop_time=1.0,
        output_interval=0.002,
        input=signal.astype([("time", float), ("true_value", float)]),
        start_values={"delay": 0.03, "sample_period": 0.01, "quantization": 0.001},
    )
    np.testing.assert_array_equal(container["vision.measured_value"], alone["measured_value"])
    assert container["vision.measured_value"][-1] == 0.5


def test_connected_input_cannot_be_exposed(tmp_path, project_fmus):
    with pytest.raises(InputError, match=r"input 'arm.motor_angle': is connected inside the system"):
        export_fmu(PAPER_B, tmp_path / "e1.fmu", inputs=["arm.motor_angle"])


def test_an_fmi3_container_of_fmi2_or_fmi3_components_steps_as_the_fmi2_one_bit_for_bit(
    tmp_path, paper_b_fmu, project_fmus, fmi3_fmus
):
    """The container's FMI 3.0 interface (`export --fmu --fmi 3`) over the FMI 2.0 components, and
    over their FMI 3.0 builds (nested FMI 3.0 FMUs, which sample inside their steps), in fmpy."""
    from test_fmi3 import system_with

    over2 = export_fmu(PAPER_B, tmp_path / "over2.fmu", fmi=3)
    every3 = {"Trajectory", "MotorServo", "GravityArm", "IncrementalEncoder", "Sensor"}
    every3 |= {"AlgebraicMassIdentifier", "LeastSquaresMassIdentifier"}
    system3 = system_with(tmp_path / "three", "paper_b/experiment1.ssd", {2: project_fmus, 3: fmi3_fmus}, every3)
    over3 = export_fmu(system3, tmp_path / "over3.fmu", fmi=3)
    two = fmpy.simulate_fmu(str(paper_b_fmu), stop_time=2.0, output_interval=0.002)
    for fmu in (over2, over3):
        assert validate_fmu(str(fmu)) == [] and read_model_description(str(fmu)).fmiVersion == "3.0"
        three = fmpy.simulate_fmu(str(fmu), stop_time=2.0, output_interval=0.002)
        assert three.dtype.names == two.dtype.names and len(three) == len(two) == 1001
        for name in two.dtype.names:
            assert np.array_equal(three[name], two[name]), name
    names = zipfile.ZipFile(over3).namelist()
    assert "resources/strain_gauge/binaries/x86_64-linux/Sensor.so" in names  # an FMI 3.0 build inside


def test_export_fmu_command_writes_fmi3_with_fmi_3_and_refuses_it_with_ssp(tmp_path, project_fmus, capsys):
    out = tmp_path / "e1.fmu"
    assert main(["export", str(PAPER_B), "--fmu", str(out), "--fmi", "3", "--output", "arm.tip_angle"]) == 0
    assert read_model_description(str(out)).fmiVersion == "3.0"
    assert "binaries/x86_64-linux/container_fmu.so" in zipfile.ZipFile(out).namelist()
    assert main(["export", str(PAPER_B), "--ssp", str(tmp_path / "e1.ssp"), "--fmi", "3"]) == 2
    assert "--fmi 3: applies to --fmu only. Fix: leave it out with --ssp" in capsys.readouterr().err
    assert not (tmp_path / "e1.ssp").exists()
