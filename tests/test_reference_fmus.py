"""The FMI 3.0 Reference FMUs (modelica/Reference-FMUs) in our master: Dahlquist, Stair and
BouncingBall each in a system of their own, against fmpy's own run of the same FMU; and
Feedthrough spliced into a connection of paper B's experiment 1, every other signal unchanged;
Clocks, Scheduled Execution only, refused with the reason.

CI cannot download them: these tests run where FLEXFMU_REFERENCE_FMUS names a folder of their FMI
3.0 builds (docs/other_tools.md says how to build them with cmake), and are skipped elsewhere."""

from __future__ import annotations

import os
from pathlib import Path

import fmpy
import numpy as np
import pytest
from test_fmi3 import spliced, system_with

from flexfmu import run_system
from flexfmu.ssp import ssd_writer

FOLDER = Path(os.environ.get("FLEXFMU_REFERENCE_FMUS", "/nonexistent"))
pytestmark = [
    pytest.mark.integration,
    pytest.mark.skipif(
        not (FOLDER / "Dahlquist.fmu").is_file(),
        reason="set FLEXFMU_REFERENCE_FMUS to a folder of the FMI 3.0 Reference FMUs (docs/other_tools.md)",
    ),
]
STEP = 0.01  # our master's step and fmpy's output interval

CASES = {"Dahlquist": ("x",), "Stair": ("counter",), "BouncingBall": ("h", "v")}


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_reference_fmu_runs_in_our_master_as_in_fmpy(tmp_path, name):
    fmu = FOLDER / f"{name}.fmu"
    assert fmpy.read_model_description(str(fmu)).fmiVersion == "3.0"
    system = ssd_writer.write(tmp_path / f"{name}.ssd", [ssd_writer.component("model", fmu, str(STEP))], stop=3.0)
    ours = run_system(system)
    theirs = fmpy.simulate_fmu(str(fmu), stop_time=3.0, output_interval=STEP, output=list(CASES[name]))
    assert ours.failure is None and len(ours.time) == len(theirs) == 301
    for variable in CASES[name]:
        assert np.array_equal(ours[f"model.{variable}"], theirs[variable]), variable  # the same steps: bit for bit
    assert np.ptp(ours[f"model.{CASES[name][0]}"]) > 0  # it moved


def test_the_reference_feedthrough_spliced_into_a_connection_leaves_every_other_signal_bit_identical(
    tmp_path, project_fmus
):
    plain = system_with(tmp_path, "paper_b/experiment1.ssd", {2: project_fmus}, set())
    splice = spliced(
        plain,
        FOLDER / "Feedthrough.fmu",
        ("strain_gauge", "measured_value"),
        ("algebraic", "coupling_torque"),
        ("Float64_continuous_input", "Float64_continuous_output"),
    )
    before = run_system(plain, seed=1, stop_time=2.0)
    after = run_system(splice, seed=1, stop_time=2.0)
    assert after.failure is None
    for name, values in before.signals.items():
        assert np.array_equal(after[name], values), name
    assert np.array_equal(after["splice.Float64_continuous_output"], before["strain_gauge.measured_value"])


def test_the_reference_clocks_fmu_scheduled_execution_only_is_refused_with_the_reason(tmp_path):
    from flexfmu.importer.errors import InputError

    system = ssd_writer.write(tmp_path / "clocks.ssd", [ssd_writer.component("model", FOLDER / "Clocks.fmu", "0.1")])
    with pytest.raises(
        InputError, match=r"no CoSimulation or ModelExchange interface \(it is Scheduled Execution only\)"
    ):
        run_system(system)
