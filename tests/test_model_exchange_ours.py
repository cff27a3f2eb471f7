"""Our own FMUs as Model Exchange: a model that declares continuous states (paper B's GravityArm)
builds into an FMU offering Model Exchange beside co-simulation, through the FMI 2.0 runtime's
Model Exchange functions (flexfmu/fmi/continuous.py). fmpy integrates it to the co-simulation's
answer; experiment 1 with the arm as Model Exchange (systems/paper_b/experiment1_model_exchange.ssd)
identifies the mass the co-simulation run does; and the bad inputs of a Model Exchange component
are refused naming the file, the element or the call."""

from __future__ import annotations

import re
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real

from flexfmu import load_system
from flexfmu.importer.errors import InputError
from flexfmu.master import model_exchange
from flexfmu.master.run import execute
from flexfmu.reports.paper_b import convergence_time

pytestmark = pytest.mark.integration

PAPER_B = Path(__file__).resolve().parent.parent / "systems" / "paper_b"
# The coupling error docs/other_tools.md states for experiment 1's final estimate: the largest
# difference between a co-simulation scheme's and the monolithic reference's (Jacobi at 2 ms)
COUPLING_ERROR = 0.0003  # kg


def test_the_gravity_arm_fmu_offers_model_exchange_as_the_standard_declares_it(project_fmus):
    md = read_model_description(str(project_fmus["GravityArm"]), validate=True)
    assert md.modelExchange is not None and md.coSimulation is not None
    assert md.numberOfContinuousStates == 2 and md.numberOfEventIndicators == 0
    derivatives = {u.variable.name: u.variable.derivative.name for u in md.derivatives}
    assert derivatives == {"der(tip_angle)": "tip_angle", "der(tip_rate)": "tip_rate"}
    units = {u.variable.name: u.variable.unit for u in md.derivatives}
    assert units == {"der(tip_angle)": "rad/s", "der(tip_rate)": "rad/s2"}


def _ramp(rate: float, stop: float) -> np.ndarray:
    """The motor turning at `rate` from 90 degrees, as fmpy's input signal."""
    t = np.linspace(0.0, stop, 201)
    rows = [(x, np.pi / 2 + rate * x, rate) for x in t]
    return np.array(rows, dtype=[("time", float), ("motor_angle", float), ("motor_rate", float)])


def test_fmpy_integrates_its_model_exchange_to_its_co_simulation_s_answer(project_fmus):
    """The link swinging as the motor turns at 1 rad/s: fmpy's CVode over the Model Exchange
    equations and the FMU's own Runge-Kutta over 1 ms steps agree to 1e-6 rad, 1e-4 rad/s; the tip
    moves 0.9 rad. (The coupling torque is recorded with the input of the step's start in fmpy's
    co-simulation, one row behind: not compared.)"""
    fmu, stop = str(project_fmus["GravityArm"]), 1.0
    runs = {
        kind: simulate_fmu(
            fmu,
            fmi_type=kind,
            stop_time=stop,
            step_size=0.001,
            output_interval=0.001,
            relative_tolerance=1e-10,
            input=_ramp(-1.0, stop),
            output=["tip_angle", "tip_rate", "coupling_torque"],
        )  # fmt: skip
        for kind in ("ModelExchange", "CoSimulation")
    }
    me, cs = runs["ModelExchange"], runs["CoSimulation"]
    assert abs(cs["tip_angle"][-1] - cs["tip_angle"][0]) > 0.9
    np.testing.assert_allclose(me["tip_angle"], cs["tip_angle"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(me["tip_rate"], cs["tip_rate"], rtol=0, atol=1e-4)


def test_experiment1_with_a_model_exchange_arm_identifies_the_same_mass(project_fmus):
    """Within the coupling error: the final algebraic estimate, and the time it comes within 5 %."""
    runs = {}
    for name in ("experiment1", "experiment1_model_exchange"):
        desc = load_system(PAPER_B / f"{name}.ssd")
        runs[name] = execute(desc)
        assert runs[name].failure is None
    me, cs = runs["experiment1_model_exchange"], runs["experiment1"]
    assert load_system(PAPER_B / "experiment1_model_exchange.ssd").components["arm"].info.interface == "ModelExchange"
    estimate = np.asarray(me["algebraic.mass_estimate"])
    assert abs(estimate[-1] - np.asarray(cs["algebraic.mass_estimate"])[-1]) < COUPLING_ERROR
    assert abs(estimate[-1] - 1.69) < 0.01
    times = [convergence_time(r.time, np.asarray(r["algebraic.mass_estimate"]), 1.69, 0.05) for r in (me, cs)]
    assert times[0] == pytest.approx(times[1], abs=0.01)
    # the same arm: the coupling torque the strain gauge reads, to a thousandth of its 12 N.m
    assert np.max(np.abs(np.asarray(me["arm.coupling_torque"]) - np.asarray(cs["arm.coupling_torque"]))) < 0.012


def test_a_derivative_the_model_cannot_give_is_an_error_naming_the_call_and_time(project_fmus, tmp_path):
    fmu = project_fmus["GravityArm"]
    md = read_model_description(str(fmu))
    with zipfile.ZipFile(fmu) as z:
        z.extractall(tmp_path / "arm")
    messages: list[str] = []
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, text: messages.append(text.decode()))
    model = FMU2Model(
        guid=md.guid, unzipDirectory=str(tmp_path / "arm"), modelIdentifier="GravityArm", instanceName="arm"
    )
    model.instantiate(callbacks=callbacks)
    try:
        model.setupExperiment(startTime=0.0)
        model.enterInitializationMode()
        model.exitInitializationMode()
        model.newDiscreteStates()
        model.enterContinuousTimeMode()
        model.setTime(0.25)
        dx = (fmi2Real * 2)()
        model.getDerivatives(dx, 2)
        assert dx[0] == 0.0 and abs(dx[1]) < 1e-9  # at rest in its static equilibrium
        added = next(v.valueReference for v in md.modelVariables if v.name == "added_mass")
        model.setReal([added], [-5.0])
        with pytest.raises(FMICallException, match="fmi2GetDerivatives"):
            model.getDerivatives(dx, 2)
    finally:
        model.freeInstance()
        model.freeLibrary()
    assert messages == [
        "arm: ValueError in fmi2GetDerivatives at t=0.25 s: tip mass -3.31 kg (tip_mass + added_mass) must be > 0 "
        "(gravity_arm.py:" + messages[0].rsplit(":", 1)[-1]
    ]


def _edited(tmp_path: Path, system: str, fmu: Path, old: str, new: str, description: tuple[str, str] | None = None):
    """A copy of a shipped paper B system whose arm's fx:Solver reads `new` for `old`; with
    `description`, its arm's FMU a copy whose modelDescription.xml has that pattern removed."""
    folder = tmp_path / "paper_b"
    shutil.copytree(PAPER_B, folder)
    text = (PAPER_B / system).read_text()
    assert old in text
    text = text.replace(old, new).replace('source="../../build/fmus/', f'source="{fmu.parent}/')
    if description is not None:
        copy = tmp_path / "GravityArm.fmu"
        with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(copy, "w") as dst:
            for item in src.infolist():
                data = src.read(item)
                if item.filename == "modelDescription.xml":
                    data = re.sub(description[0].encode(), description[1].encode(), data, flags=re.S)
                dst.writestr(item, data)
        text = text.replace(f'source="{fmu}"', f'source="{copy}"')
    (folder / system).write_text(text)
    return folder / system


@pytest.mark.parametrize(
    "old, new, said",
    [
        ('solver="CVode"', 'solver="Euler"', r"fx:Solver.*solver.*'Euler'"),
        ('relativeTolerance="1e-8"', 'relativeTolerance="-1e-8"', r"relativeTolerance -1e-08 is not between 0 and 1"),
        ('maxStep="0.0005"', 'maxStep="0"', r"maxStep"),
    ],
    ids=["unknown solver", "negative tolerance", "zero largest step"],
)
def test_a_solver_that_cannot_be_is_refused_before_anything_runs(project_fmus, tmp_path, old, new, said):
    system = _edited(tmp_path, "experiment1_model_exchange.ssd", project_fmus["GravityArm"], old, new)
    with pytest.raises(InputError, match=said) as raised:
        load_system(system)
    assert "experiment1_model_exchange.ssd" in str(raised.value)


def test_a_model_exchange_fmu_without_the_derivatives_it_declares_is_refused(project_fmus, tmp_path):
    system = _edited(
        tmp_path, "experiment1_model_exchange.ssd", project_fmus["GravityArm"], "", "",
        description=(r"<Derivatives>.*?</Derivatives>", ""),
    )  # fmt: skip
    with pytest.raises(InputError, match=r"'der\(tip_angle\)' is declared the derivative of 'tip_angle', and "
                       r"ModelStructure's Derivatives does not list it"):  # fmt: skip
        load_system(system)


def test_an_event_iteration_that_never_settles_stops_the_run_naming_the_fmu_and_time(project_fmus, monkeypatch):
    """The FMU asking for one more discrete-state update, always: the bound ends it, and the run
    stops cleanly with the component, the call, the time and why."""
    monkeypatch.setattr(
        model_exchange.ModelExchange2, "_update_discrete_states", lambda self: (True, False, False, 0.0)
    )
    result = execute(load_system(PAPER_B / "experiment1_model_exchange.ssd"), check=False)
    failure = result.failure
    assert failure is not None and failure.component == "arm" and failure.call == "event iteration"
    assert failure.time == 0.0 and "still needed an update after 100 calls" in failure.message
