"""fmpy's own SSP master, `fmpy.ssp.simulation.simulate_ssp`, on paper B's exports, run as a user who
reads fmpy's documentation runs it. docs/other_tools.md ("fmpy's own SSP master") states what it
gives and why; each statement there is held here:

- it starts every connector at 0.0, so the first step answers a motor angle of 0.0 with a coupling
  torque of c·π/2 (3.9 kN·m) and a motor command of 0.0 with the drive at its limit;
- at 2 ms the drive then never leaves its limit and the loop grows until the encoder's count leaves
  the 32-bit range, where the encoder answers fmi2GetInteger with fmi2Error, saying so;
- at 0.5 ms the drive leaves its limit, the run stays bounded, and the algebraic identifier, which
  restarts once it has converged, ends as our Jacobi run of the same step does in experiment 1;
  the least-squares identifiers, which never forget, keep the first step's samples;
- with the connectors started from the FMUs' outputs after initialization (the change proposed to
  fmpy in docs/fmpy_simulate_ssp.md), the same loop at 2 ms is our master's Jacobi run."""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.ssp import simulation

from flexfmu import load_system
from flexfmu.master.run import execute
from flexfmu.physics.gravity_link import STIFFNESS
from flexfmu.ssp.export import export_ssp

pytestmark = pytest.mark.integration

PAPER_B = Path(__file__).parent.parent / "systems" / "paper_b"
STOP = {"experiment1": 5.0, "pick_and_place": 6.0}  # the systems' DefaultExperiment
HALF_MS = Fraction(1, 2000)  # the step docs/other_tools.md gives for fmpy's master
DELTA = 0.02  # the algebraic identifier's convergence test, in both systems


@pytest.fixture(scope="module")
def exported(tmp_path_factory, project_fmus) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("fmpy_ssp")
    return {name: export_ssp(PAPER_B / f"{name}.ssd", out / f"{name}.ssp") for name in STOP}


def _jacobi(archive: Path, stop: float, step: Fraction):
    """Our master's Jacobi run of the archive, every component at `step`, as fmpy steps them."""
    desc = dataclasses.replace(load_system(archive, stop_time=stop), algorithm="jacobi", base_step=step)
    desc = dataclasses.replace(
        desc, components={n: dataclasses.replace(s, step=step) for n, s in desc.components.items()}
    )
    return execute(desc)


def _final(run, name: str) -> float:
    return float(np.asarray(run[name])[-1])


@pytest.mark.parametrize("system", sorted(STOP))
def test_fmpy_at_2ms_grows_until_the_encoder_count_overflows(exported, system, capfd):
    with pytest.raises(FMICallException, match="fmi2GetInteger"):
        simulation.simulate_ssp(str(exported[system]), stop_time=2.0, step_size=0.002)
    said = capfd.readouterr()
    assert "encoder" in said.out + said.err and "out of the range of a 32-bit integer" in said.out + said.err


@pytest.mark.parametrize("system", sorted(STOP))
def test_fmpy_at_half_a_millisecond_is_bounded_and_identifies(exported, system):
    stop = STOP[system]
    theirs = simulation.simulate_ssp(str(exported[system]), stop_time=stop, step_size=float(HALF_MS))
    ours = _jacobi(exported[system], stop, HALF_MS)
    # the zero start: the arm rests vertical (θm = θt = π/2) and is handed θm = 0.0
    assert theirs["arm.coupling_torque"][0] == pytest.approx(-STIFFNESS * math.pi / 2, rel=1e-3)
    for name in theirs.dtype.names:
        assert np.all(np.isfinite(theirs[name].astype(float))), name
    after = theirs["time"] > 0.5
    peak = np.abs(np.asarray(ours["arm.coupling_torque"])).max()
    assert np.abs(theirs["arm.coupling_torque"][after]).max() < 1.1 * peak
    true_mass = float(theirs["arm.actual_tip_mass"][-1])
    algebraic = float(theirs["algebraic.mass_estimate"][-1])
    assert abs(algebraic - true_mass) <= DELTA * true_mass
    if system == "experiment1":  # one restart after the transient: the same window as ours
        assert algebraic == pytest.approx(_final(ours, "algebraic.mass_estimate"), abs=1e-3)
    for identifier in ("least_squares", "filtered_least_squares"):  # they keep the first samples
        assert float(theirs[f"{identifier}.mass_estimate"][-1]) < 0.5 * _final(ours, f"{identifier}.mass_estimate")


@pytest.fixture
def connectors_started_from_outputs(monkeypatch):
    """fmpy's loop with the change docs/fmpy_simulate_ssp.md proposes: before the first step, every
    output connector takes its FMU's value after initialization and every connection moves it."""
    original = simulation.do_step
    started: set[int] = set()

    def do_step(component, time, step_size):
        system = component.parent
        if id(system) not in started:
            started.add(id(system))
            for c in simulation.find_components(system):
                for k in c.connectors:
                    if k.kind == "output":
                        k.value = simulation.get_value(c, k.name)
            for start, end in simulation.get_connections(system):
                end.value = start.value
        original(component, time, step_size)

    monkeypatch.setattr(simulation, "do_step", do_step)


@pytest.mark.parametrize("system", sorted(STOP))
def test_fmpy_with_started_connectors_is_our_jacobi_run_at_2ms(exported, system, connectors_started_from_outputs):
    stop, step = STOP[system], Fraction(1, 500)
    theirs = simulation.simulate_ssp(str(exported[system]), stop_time=stop, step_size=float(step))
    ours = _jacobi(exported[system], stop, step)
    # fmpy's row k holds the values after the step from its time: ours at the next point. Its time
    # is a running sum of the step, which can end one step past the stop time: compared up to it.
    n = min(len(theirs), len(ours.time) - 1)
    assert n >= round(stop / float(step)) and theirs["time"][n - 1] == pytest.approx(stop - float(step))
    for name in (
        "motor.motor_angle",
        "motor.motor_rate",
        "arm.tip_angle",
        "arm.coupling_torque",
        "encoder.measured_angle",
    ):
        np.testing.assert_allclose(theirs[name][:n], np.asarray(ours[name])[1 : n + 1], rtol=0, atol=1e-9, err_msg=name)
