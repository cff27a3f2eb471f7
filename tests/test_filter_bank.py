"""The filter-bank supervisor: prediction-error identification of the pendulum from its let-go
(flexfmu/control/filter_bank.py, flexfmu/models/filter_bank_supervisor.py) and its system."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from flexfmu import run_system
from flexfmu.models import FilterBankSupervisor

SYSTEM = Path(__file__).parent.parent / "systems" / "paper_a" / "adaptive_drop_filter_bank.ssd"
OUTPUTS = [
    "arm.pendulum_angle",
    "arm.payload_position",
    "supervisor.adapted",
    "supervisor.identifying",
    "supervisor.pendulum_length_estimate",
    "supervisor.pendulum_frequency",
    "supervisor.swing_amplitude",
    "supervisor.adaptations",
    "controller.active_design_length",
]


def hz_of(length: float) -> float:
    return math.sqrt(9.81 / length) / (2 * math.pi)


def length_of(hz: float) -> float:
    return 9.81 / (2 * math.pi * hz) ** 2


@pytest.mark.parametrize("hz", [1.7, 2.013, 2.44])
def test_the_bank_finds_a_linear_pendulum_between_its_candidates(hz):
    """The linear arm of a pendulum off the grid, swinging freely (no noise, no large-swing correction):
    the least prediction error, refined between the candidates 0.025 Hz apart, is its frequency."""
    from flexfmu.control.lqg import SAMPLE_TIME, estimator_model
    from flexfmu.physics.linear_plant import plant_matrices

    A, B, _, C = estimator_model(plant_matrices(length_of(hz), True), SAMPLE_TIME, True)
    x = np.zeros(A.shape[0])
    x[6] = 0.3  # the pendulum angle (six arm modes, then the pendulum), 17 deg
    s = FilterBankSupervisor()
    s.swing_slowdown = 0.0
    s.initialize(0.0)
    rng = np.random.default_rng(0)
    angles = []
    for k in range(round(s.decision_time * 60)):
        u = 0.01 * rng.normal()  # the hub torque is known to the bank: any will do
        s.payload_position_measured, s.payload_orientation_measured, s.hub_rate_measured = C @ x
        s.hub_torque = u
        s.step(k / 60, 1 / 60)
        angles.append(x[6])
        x = A @ x + B[:, 0] * u
    assert s.adapted and s.adaptations == 1
    assert s.pendulum_frequency == pytest.approx(hz, rel=2e-3)
    # the amplitude over the last 0.5 s (the arm takes some of the swing's energy), as the nearest
    # candidate estimates it
    assert s.swing_amplitude == pytest.approx(np.max(np.abs(angles[-30:])), rel=0.03)
    assert s.pendulum_length_estimate == pytest.approx(length_of(s.pendulum_frequency), rel=1e-9)


def test_nothing_is_scheduled_while_held_nor_for_a_pendulum_that_does_not_swing():
    s = FilterBankSupervisor()
    s.pendulum_release = 0.0
    s.initialize(0.0)
    for k in range(120):  # held: the rigid design, no identification
        s.step(k / 60, 1 / 60)
        assert not s.identifying and not s.adapted
    s.pendulum_release = 1.0
    rng = np.random.default_rng(1)
    for k in range(120, 120 + 100):  # let go, hanging still: only sensor noise
        s.payload_position_measured, s.payload_orientation_measured, s.hub_rate_measured = rng.normal(
            0, [0.001, 0.005, 0.002]
        )
        s.step(k / 60, 1 / 60)
    assert not s.identifying and not s.adapted and s.adaptations == 0
    assert 0 < s.swing_amplitude < s.min_swing


@pytest.mark.parametrize(
    "name, value, message",
    [
        ("decision_time", 0.05, "'decision_time' = 0.05 s: give 0.2 to 5 s"),
        ("sample_time", 0.01, "'sample_time' = 0.01: the filters are sampled at 1/60 s"),
        ("torque_noise", 0.0, "'torque_noise' and 'bob_noise' must be above 0"),
    ],
)
def test_bad_parameters_are_refused_by_name(name, value, message):
    s = FilterBankSupervisor()
    setattr(s, name, value)
    with pytest.raises(ValueError, match=message):
        s.initialize(0.0)


@pytest.mark.parametrize("hz, seed", [(1.55, 3), (2.2, 4), (2.45, 5)])
def test_a_drop_it_is_told_of_is_identified_within_the_targets(project_fmus, hz, seed):
    """Told of the let-go, between the report's pendulums, noisy sensors: adapted at most 1.5 s after
    the let-go (the paper: 1.8 s), frequency within 3 %, and the pendulum damped after it."""
    r = run_system(
        SYSTEM,
        seed=seed,
        stop_time=9.0,
        parameters={"arm.pendulum_length": length_of(hz), "supervisor.let_go": "told"},
        outputs=OUTPUTS,
    )
    t = r.time
    adapted = t[np.argmax(r["supervisor.adapted"] > 0)]
    assert 2.2 + 1.2 < adapted <= 2.2 + 1.5
    assert hz_of(r["supervisor.pendulum_length_estimate"][-1]) == pytest.approx(hz, rel=0.03)
    assert math.radians(25) < r["supervisor.swing_amplitude"][-1] < math.radians(45)
    assert r["controller.active_design_length"][-1] > 0
    assert t[np.degrees(np.abs(r["arm.pendulum_angle"])) > 5][-1] < adapted + 3.5


def test_a_caught_pendulum_brings_back_the_rigid_design_and_is_identified_again_when_let_go(project_fmus):
    """2.0 Hz dropped at 2.2 s, caught at 6 s and shortened to 2.4 Hz while held, let go at 7 s."""
    table = "0 0 0 0 0; 2.2 0 0 0 0; 2.2 0 1 0 0; 6 0 1 0 0; 6 0 1 0 1; 7 0 1 0 1; 7 0 1 0 0"
    r = run_system(
        SYSTEM,
        seed=2,
        stop_time=11.0,
        outputs=OUTPUTS,
        parameters={"scenario.table": table, "arm.relocked_length": length_of(2.4), "supervisor.let_go": "told"},
    )
    t = r.time
    schedules = t[np.nonzero(np.diff(r["supervisor.adaptations"]) > 0)[0] + 1]
    assert len(schedules) == 3
    assert 3.4 < schedules[0] <= 3.7 and 6.0 < schedules[1] < 6.05 and 8.2 < schedules[2] <= 8.5
    design = r["controller.active_design_length"]
    assert np.all(design[(t > 6.05) & (t < 8.2)] == 0)  # the rigid design while held and identified
    assert hz_of(r["supervisor.pendulum_length_estimate"][-1]) == pytest.approx(2.4, rel=0.03)
    assert design[-1] > 0


def test_the_onset_detector_stays_quiet_at_rest_and_dates_a_change():
    """The locked arm at rest, only sensor noise: no alarm in 20 s. Then the hub rate steps by 20 mrad/s
    (ten times its noise): an alarm within a few samples, dated back to the step."""
    from flexfmu.control.filter_bank import onset_detector

    detector = onset_detector()
    rng = np.random.default_rng(3)
    noise = [0.001, 0.005, 0.002]
    assert all(detector.update(rng.normal(0, noise), 0.0) is None for _ in range(1200))
    for k in range(30):  # noqa: B007 (k, the windows it took, is read after the loop)
        back = detector.update(rng.normal(0, noise) + [0, 0, 0.02], 0.0)
        if back is not None:
            break
    assert back is not None and k < 5 and back in (k, k + 1)


def test_bad_let_go_mode_is_refused():
    s = FilterBankSupervisor()
    s.let_go = "guessed"
    with pytest.raises(ValueError, match="'let_go' = 'guessed': give 'told'"):
        s.initialize(0.0)


def test_as_shipped_the_let_go_is_found_in_the_data_and_identified_within_the_targets(project_fmus):
    """adaptive_drop_filter_bank.ssd binds let_go 'detected': nobody tells it of the release at 2.2 s."""
    r = run_system(SYSTEM, seed=4, stop_time=5.0, outputs=OUTPUTS, parameters={"arm.pendulum_length": length_of(2.2)})
    t = r.time
    started = t[np.argmax(r["supervisor.identifying"] > 0)]
    adapted = t[np.argmax(r["supervisor.adapted"] > 0)]
    assert 2.2 < started < 2.2 + 0.2 and 2.2 + 1.3 < adapted <= 2.2 + 1.5
    assert hz_of(r["supervisor.pendulum_length_estimate"][-1]) == pytest.approx(2.2, rel=0.03)


def test_with_the_let_go_found_in_the_data_a_push_on_the_free_pendulum_is_identified(project_fmus):
    """adaptive_disturbance's experiment: a push on the pad with the pendulum locked (1 s), the pendulum
    let go hanging still (4 s), a push with it free (7 s). Only the last is a pendulum swinging."""
    from flexfmu.reports.paper_a_adaptive import scenario_of

    r = run_system(
        SYSTEM,
        seed=1,
        stop_time=9.5,
        outputs=OUTPUTS,
        parameters=scenario_of("adaptive_disturbance.ssd", "release_angle"),
    )
    t = r.time
    assert np.any(r["supervisor.identifying"][t < 3.0] > 0)  # the first push did start an identification
    adapted = t[np.argmax(r["supervisor.adapted"] > 0)]
    assert 7.0 + 1.3 <= adapted < 7.0 + 1.5
    assert hz_of(r["supervisor.pendulum_length_estimate"][-1]) == pytest.approx(2.0, rel=0.03)
