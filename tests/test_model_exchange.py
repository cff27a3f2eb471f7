"""Model Exchange components (flexfmu/master/model_exchange.py): the FMI Reference FMUs, FMI 2.0 and
3.0, run in a system as Model Exchange (fx:Solver interface="ModelExchange"), integrated by the
master with CVode, give fmpy's own Model Exchange result (`simulate_fmu` with CVode and the same
tolerance, at the communication step): to 1e-9, every output at every row. The FMUs are built from
../shared/thirdparty by .ci/run (FLEXFMU_REFERENCE_FMUS for FMI 3.0, FLEXFMU_REFERENCE_FMUS2 for
FMI 2.0); without them these tests skip."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from flexfmu import load_system
from flexfmu.cli import main
from flexfmu.master.run import execute

pytestmark = pytest.mark.integration

FOLDERS = {"3.0": os.environ.get("FLEXFMU_REFERENCE_FMUS", ""), "2.0": os.environ.get("FLEXFMU_REFERENCE_FMUS2", "")}
CASES = {  # FMU: (stop time, communication step); Stair asks to end the simulation at 9 s
    "BouncingBall": (3.0, 0.01),
    "Dahlquist": (10.0, 0.01),
    "VanDerPol": (20.0, 0.01),
    "Stair": (10.0, 0.1),
    "Feedthrough": (2.0, 0.01),  # no states: every output its input's start value, at every row
    "Roberts": (10.0, 0.01),  # stiff (rate constants 0.04 to 3e7), FMI 3.0 only; from 0, not its 1e-5
    "Resource": (1.0, 0.1),  # its output read from the file in its resources folder
}
FMI3_ONLY = {"Roberts"}  # and StateSpace, whose outputs are arrays: our master records scalars only
RUNS = [
    (version, name) for name in sorted(CASES) for version in ("2.0", "3.0") if version == "3.0" or name not in FMI3_ONLY
]
TOLERANCE = 1e-6  # the solver's relative tolerance, ours and fmpy's
AGREE = 1e-9  # our rows against fmpy's


def _fmu(version: str, name: str) -> Path:
    fmu = Path(FOLDERS[version]) / f"{name}.fmu"
    if not FOLDERS[version] or not fmu.is_file():
        variable = "FLEXFMU_REFERENCE_FMUS" if version == "3.0" else "FLEXFMU_REFERENCE_FMUS2"
        pytest.skip(f"set {variable} to a folder of the FMI {version} Reference FMUs (docs/other_tools.md)")
    return fmu


def _system(tmp_path: Path, fmu: Path, stop: float, step: float, solver: str | None) -> Path:
    notes = [f'<fx:Stepping stepSize="{step}"/>', *([solver] if solver else [])]  # SSP: one element a note
    annotation = (
        "<ssd:Annotations>"
        + "".join(f'<ssc:Annotation type="org.flexfmu">{n}</ssc:Annotation>' for n in notes)
        + "</ssd:Annotations>"
    )
    ssd = tmp_path / f"{fmu.stem}.ssd"
    ssd.write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
        'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:fx="https://flexfmu.org/ssp/1" '
        f'version="1.0" name="{fmu.stem}">\n'
        f'  <ssd:System name="{fmu.stem}"><ssd:Elements>\n'
        f'    <ssd:Component name="m" source="{fmu}">{annotation}</ssd:Component>\n'
        "  </ssd:Elements></ssd:System>\n"
        f'  <ssd:DefaultExperiment startTime="0" stopTime="{stop}"/>\n'
        "</ssd:SystemStructureDescription>\n"
    )
    return ssd


ME = f'<fx:Solver interface="ModelExchange" relativeTolerance="{TOLERANCE}"/>'


@pytest.mark.parametrize("version, name", RUNS)
def test_a_reference_fmu_as_model_exchange_gives_fmpy_s_model_exchange_result(tmp_path, version, name):
    stop, step = CASES[name]
    fmu = _fmu(version, name)
    desc = load_system(_system(tmp_path, fmu, stop, step, ME))
    assert desc.components["m"].info.interface == "ModelExchange"
    ours = execute(desc, check=False)
    theirs = simulate_fmu(
        str(fmu),
        fmi_type="ModelExchange",
        solver="CVode",
        start_time=0.0,
        stop_time=stop,
        output_interval=step,
        relative_tolerance=TOLERANCE,
        record_events=False,
    )
    if name == "Stair":  # the FMU asks to end at 9 s: both stop there, our run saying why
        assert ours.failure is not None and "terminateSimulation" in ours.failure.message
        assert len(ours.time) == len(theirs) and ours.time[-1] == pytest.approx(8.9)
    else:
        assert ours.failure is None and len(ours.time) == len(theirs)
    np.testing.assert_allclose(ours.time, theirs["time"], rtol=0, atol=1e-12)
    compared = [n for n in ours.signals if n.split(".", 1)[1] in theirs.dtype.names]
    assert compared
    for n in compared:
        np.testing.assert_allclose(ours[n], theirs[n.split(".", 1)[1]], rtol=0, atol=AGREE, err_msg=n)


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_bouncing_ball_bounces_when_fmpy_s_does(tmp_path, version):
    """The state events: the ball's velocity turns up at the same rows as in fmpy's run, 8 times in 3 s."""
    fmu = _fmu(version, "BouncingBall")
    ours = execute(load_system(_system(tmp_path, fmu, 3.0, 0.01, ME)))
    theirs = simulate_fmu(
        str(fmu), fmi_type="ModelExchange", solver="CVode", stop_time=3.0, output_interval=0.01,
        relative_tolerance=TOLERANCE, record_events=False,
    )  # fmt: skip
    ups, fmpy_ups = (np.nonzero((v[:-1] < 0) & (v[1:] > 0))[0] for v in (np.asarray(ours["m.v"]), theirs["v"]))
    assert len(ups) >= 5 and np.array_equal(ups, fmpy_ups)
    assert np.all(np.asarray(ours["m.h"]) > -1e-6)  # each event found at the floor, none passed through


def test_an_fmu_with_both_interfaces_runs_as_co_simulation_unless_the_system_asks(tmp_path, capsys):
    fmu = _fmu("3.0", "BouncingBall")
    plain = load_system(_system(tmp_path, fmu, 1.0, 0.01, None))
    assert plain.components["m"].info.interface == "CoSimulation" and plain.components["m"].solver is None
    asked = _system(tmp_path, fmu, 1.0, 0.01, ME)
    assert main(["validate", str(asked)]) == 0
    said = capsys.readouterr().out
    assert "ModelExchange (CVode, relative tolerance 1e-06, largest step a fiftieth of the run)" in said


def test_state_space_whose_states_and_outputs_are_arrays_runs_as_model_exchange(tmp_path):
    """StateSpace (FMI 3.0): its arrays are neither connected nor recorded, its states integrated by
    CVode all the same; the run reaches its stop time with fmpy's rows."""
    fmu = _fmu("3.0", "StateSpace")
    ours = execute(load_system(_system(tmp_path, fmu, 10.0, 0.01, ME)), check=False)
    theirs = simulate_fmu(str(fmu), fmi_type="ModelExchange", solver="CVode", stop_time=10.0, output_interval=0.01,
                          relative_tolerance=TOLERANCE, record_events=False)  # fmt: skip
    assert ours.failure is None and len(ours.time) == len(theirs) and ours.time[-1] == pytest.approx(10.0)
