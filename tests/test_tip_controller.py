"""The tip controller of paper B's arm (issue 16): its design, its closed loop, its adaptation."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from flexfmu import run_system
from flexfmu.control.tip_design import closed_loop_poles, link_frequency, tip_design, z_to_s
from flexfmu.models import GravityArm, MotorServo, TipController, Trajectory
from flexfmu.reports.adaptive_b import variant

SYSTEMS = Path(__file__).resolve().parent.parent / "systems" / "paper_b"
MASSES = (1.15, 1.69, 2.2, 2.93)


@pytest.mark.parametrize("mass", MASSES)
def test_the_link_mode_is_placed_at_the_designed_damping_and_frequency(mass):
    d = tip_design(mass)
    s = z_to_s(closed_loop_poles(d, d))  # with the Kalman filter in the loop
    wn = link_frequency(mass, 1.045, 2498.2, 9.81, math.pi / 4)
    link = s[np.argmin(np.abs(s - wn * complex(-0.7, math.sqrt(1 - 0.49))))]
    assert -link.real / abs(link) == pytest.approx(0.7, abs=1e-6)
    assert abs(link) == pytest.approx(wn, rel=1e-6)
    assert d.link_hz == pytest.approx(math.sqrt(2498.2 / (mass * 1.045**2)) / (2 * math.pi), rel=0.02)
    assert np.all(np.abs(d.observer_poles) < 1)
    # behind the servo alone the link mode is lightly damped (ζ 0.01-0.07 from 2.93 to 1.15 kg): the controller damps it
    open_loop = z_to_s(np.linalg.eigvals(d.Ad))
    assert min(-p.real / abs(p) for p in open_loop if abs(p.imag) > 0.5 * wn and abs(p) < 2 * wn) < 0.1


@pytest.mark.parametrize("mass", MASSES)
def test_a_10_percent_mass_error_keeps_the_loop_stable_and_damped(mass):
    plant = tip_design(mass)
    for error in (0.9, 1.1):
        s = z_to_s(closed_loop_poles(tip_design(mass * error), plant))
        assert np.all(s.real < 0)
        link = s[np.argmin(np.abs(s - z_to_s(plant.poles[-2:])[0]))]
        assert 0.6 < -link.real / abs(link) < 0.8


def simulate(true_mass: float, design_mass: float | None, stop: float = 4.0, ts: float = 0.002) -> np.ndarray:
    """The plain models, no sensors: type 1 (90 to 45 deg in 2 s), the servo commanded by the
    TipController (design_mass) or by the trajectory directly (None). Rows: t, reference, tip angle."""
    tr, arm, mot, tc = Trajectory(), GravityArm(), MotorServo(), TipController()
    tr.initialize(0.0)
    ref = tr.command_at(0.0)[0]
    arm.tip_mass, arm.motor_angle = true_mass, ref
    arm.initialize(0.0)
    mot.angle_command, mot.load_torque = ref, arm.coupling_torque
    mot.initialize(0.0)
    tc.tip_mass = design_mass or true_mass
    tc.reference, tc.motor_angle, tc.coupling_torque = ref, mot.motor_angle, arm.coupling_torque
    tc.initialize(0.0)
    rows = []
    for k in range(int(stop / ts)):
        t = k * ts
        ref = tr.command_at(t)[0]
        tc.reference, tc.motor_angle, tc.coupling_torque = ref, mot.motor_angle, arm.coupling_torque
        tc.update_outputs(t)
        mot.angle_command, mot.load_torque = (tc.motor_command if design_mass else ref), arm.coupling_torque
        arm.motor_angle, arm.motor_rate = mot.motor_angle, mot.motor_rate
        rows.append((t, ref, arm.tip_angle))
        tc.step(t, ts)
        mot.step(t, ts)
        arm.step(t, ts)
    return np.array(rows)


def test_the_controller_tracks_the_tip_and_damps_the_link_where_the_servo_alone_does_not():
    servo_only, controlled = simulate(2.93, None), simulate(2.93, 2.93)
    for rows in (servo_only, controlled):
        rows[:, 2] -= rows[:, 1]  # tip error
    after = servo_only[:, 0] > 2.5
    assert np.sqrt(np.mean(controlled[:, 2] ** 2)) < 0.5e-3 < 3e-3 < np.sqrt(np.mean(servo_only[:, 2] ** 2))
    assert np.ptp(controlled[after, 2]) < 0.1 * np.ptp(servo_only[after, 2])
    assert abs(controlled[-1, 2]) < 1e-4  # the gravity feed-forward: no static deflection error
    wrong = simulate(2.93, 1.69)
    assert abs(wrong[-1, 2] - wrong[-1, 1]) > 2e-3  # a wrong mass leaves the tip off


@pytest.mark.integration
def test_the_controller_adapts_to_the_grasped_mass_without_a_torque_jump():
    outputs = [
        "controller.motor_command",
        "controller.redesigns",
        "controller.design_mass",
        "motor.drive_torque",
        "algebraic.mass_estimate",
        "algebraic.converged",
        "arm.tip_angle",
        "trajectory.angle_command",
    ]
    steps = {}
    for blend in (0.1, 0.0):
        r = run_system(
            SYSTEMS / "adaptive_pick_and_place.ssd",
            seed=0,
            parameters={"controller.blend_time": blend},
            outputs=outputs,
        )
        t = r.time
        assert np.all(r["controller.design_mass"][t < 0.5] == pytest.approx(1.15))  # before the grasp
        switch = t[np.argmax(r["controller.redesigns"] > 0)]
        assert 0.5 < switch < 1.5  # identified at rest after the grasp at 0.5 s, before the lift at 1.5 s
        assert r.at("controller.design_mass", 1.5) == pytest.approx(2.93, rel=0.02)
        held = r["algebraic.mass_estimate"][-1]
        assert r["controller.design_mass"][-1] == pytest.approx(held, rel=0.005)  # follows the converged estimate
        window = (t[1:] >= switch - 0.004) & (t[1:] <= switch + 0.05)
        steps[blend] = np.max(np.abs(np.diff(r["motor.drive_torque"]))[window])
    assert steps[0.1] < 0.5 * steps[0.0]  # measured 1.4 against 5.5 N.m per sample


@pytest.mark.integration
def test_the_fixed_controller_never_redesigns(tmp_path):
    fixed = variant(SYSTEMS / "adaptive_pick_and_place.ssd", "fixed", tmp_path / "fixed.ssd")
    r = run_system(fixed, seed=0, stop_time=3.0, outputs=["controller.redesigns", "controller.design_mass"])
    assert r["controller.redesigns"][-1] == 0 and np.all(r["controller.design_mass"] == pytest.approx(1.15))


@pytest.mark.integration
def test_adaptive_report_runs(tmp_path):
    from flexfmu.cli import main

    assert main(["report", "adaptive-b", "--out", str(tmp_path), "--seeds", "1", "--workers", "2"]) == 0
    text = (tmp_path / "report.md").read_text()
    assert "## Targets" in text and "## Stability with a wrong mass" in text
    assert (tmp_path / "adaptive_pick_and_place.png").read_bytes()[:4] == b"\x89PNG"
