"""Paper B: the flexible link under gravity, its motor, trajectories and the tip-mass identifiers."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexfmu import run_system
from flexfmu.models import AlgebraicMassIdentifier, GravityArm, LeastSquaresMassIdentifier, MotorServo, Trajectory
from flexfmu.reports.paper_b import convergence_time

SYSTEMS = Path(__file__).parent.parent / "systems" / "paper_b"
MASSES = (1.150, 1.690, 2.930)
C, L, G = 2498.2, 1.045, 9.81
IDEAL_ENCODER = 10**9  # lines: a count of 1.6e-9 rad


@pytest.mark.parametrize("mass", MASSES)
def test_static_deflection_under_gravity(mass):
    arm = GravityArm()
    arm.tip_mass, arm.motor_angle = mass, math.radians(45)
    arm.initialize(0.0)
    deflection = arm.motor_angle - arm.tip_angle
    assert deflection == pytest.approx(mass * G * L * math.cos(arm.tip_angle) / C, rel=1e-12)
    assert deflection > 0.003  # 3.3 to 8.5 mrad for the three payloads: two to six counts of the encoder (1.53 mrad)
    for k in range(500):  # and it stays there
        arm.step(k * 0.002, 0.002)
    assert arm.motor_angle - arm.tip_angle == pytest.approx(deflection, abs=1e-12)


def test_arm_integration_matches_a_fine_reference():
    arm = GravityArm()
    arm.tip_mass = 1.69

    def motor(t):
        return math.radians(60) + 0.3 * math.sin(5 * t), 1.5 * math.cos(5 * t)

    arm.motor_angle, arm.motor_rate = motor(0.0)
    arm.initialize(0.0)
    x0 = [arm.tip_angle, 0.0]
    h, n = 0.002, 500
    ours = []
    for k in range(n):
        arm.motor_angle, arm.motor_rate = motor(k * h)
        arm.step(k * h, h)
        ours.append(arm.tip_angle)

    def held_rate(t, y):  # the arm's own input model: θm extrapolated with the rate of the step start
        k = math.floor(t / h + 1e-9)
        a, r = motor(k * h)
        m = 1.69
        gamma = C * (a + r * (t - k * h) - y[0])
        return [y[1], (gamma - 0.2 * y[1] - m * G * L * math.cos(y[0])) / (m * L * L)]

    ref = solve_ivp(
        held_rate, (0, n * h), x0, t_eval=np.arange(1, n + 1) * h, rtol=1e-11, atol=1e-12, max_step=h / 8
    ).y[0]
    assert np.max(np.abs(np.array(ours) - ref)) < 1e-6
    assert np.ptp(ref) > 0.3


def test_the_arm_s_model_exchange_equations_are_its_step_s():
    """derivatives(t, inputs_time), integrated by scipy over a step from the time the inputs were
    set, ends where the arm's own step does (θm extrapolated with its rate in both), to 1e-6 rad."""
    arm = GravityArm()
    arm.tip_mass, arm.motor_angle, arm.motor_rate = 1.69, math.radians(60), 0.0
    arm.initialize(0.0)
    arm.motor_rate = 2.0  # the motor starts to turn at t = 0.1 s, where the inputs are set
    x0 = (arm.tip_angle, arm.tip_rate)

    def rhs(t, y):
        arm.tip_angle, arm.tip_rate = y
        return arm.derivatives(t, 0.1)

    ode = solve_ivp(rhs, (0.1, 0.11), x0, rtol=1e-12, atol=1e-13).y[:, -1]
    arm.tip_angle, arm.tip_rate = x0
    arm.substeps = 40
    arm.step(0.1, 0.01)
    assert arm.tip_rate > 0.1  # the link has started to follow
    assert np.allclose(ode, (arm.tip_angle, arm.tip_rate), rtol=0, atol=1e-6)
    arm.tip_mass = -2.0
    with pytest.raises(ValueError, match=r"tip mass -2.0 kg \(tip_mass \+ added_mass\) must be > 0"):
        arm.derivatives(0.11, 0.1)


def test_a_continuous_state_must_be_a_real_output_or_local():
    from flexfmu.model import Model
    from flexfmu.variables import Variable

    with pytest.raises(ValueError, match=r"Bad: continuous state 'mass' is not a declared Real output or local"):

        class Bad(Model):
            variables = (Variable("mass", "parameter", 1.0, "kg", "a parameter"),)
            continuous_states = ("mass",)


def test_a_model_with_continuous_states_is_described_with_model_exchange():
    """The modelDescription the build writes for the arm: ModelExchange beside CoSimulation, der(x)
    declared as the derivatives of the states, in their units, and listed in ModelStructure."""
    import xml.etree.ElementTree as ET

    from flexfmu.packaging import model_description

    names = [v.name for v in GravityArm.variables] + ["der(tip_angle)", "der(tip_rate)"]
    skeleton = (
        '<fmiModelDescription fmiVersion="2.0" modelName="GravityArm" guid="{0}"><CoSimulation '
        'modelIdentifier="GravityArm" canGetAndSetFMUstate="true"/><ModelVariables>'
        + "".join(
            f'<ScalarVariable name="{n}" valueReference="{k}"><Real/></ScalarVariable>' for k, n in enumerate(names)
        )
        + "</ModelVariables></fmiModelDescription>"
    ).encode()
    root = ET.fromstring(
        model_description.complete(skeleton, GravityArm.variables, "arm", states=GravityArm.continuous_states)
    )
    me = root.find("ModelExchange")
    assert me is not None and me.get("modelIdentifier") == "GravityArm" and me.get("canGetAndSetFMUstate") == "true"
    assert root.get("numberOfEventIndicators") == "0"
    index = {sv.get("name"): str(k) for k, sv in enumerate(root.iter("ScalarVariable"), start=1)}
    reals = {sv.get("name"): sv.find("Real") for sv in root.iter("ScalarVariable")}
    assert reals["der(tip_angle)"].get("derivative") == index["tip_angle"]
    assert reals["der(tip_rate)"].get("derivative") == index["tip_rate"]
    assert (reals["der(tip_angle)"].get("unit"), reals["der(tip_rate)"].get("unit")) == ("rad/s", "rad/s2")
    listed = [u.get("index") for u in root.find("ModelStructure/Derivatives")]
    assert listed == [index["der(tip_angle)"], index["der(tip_rate)"]]
    initial = [int(u.get("index")) for u in root.find("ModelStructure/InitialUnknowns")]
    assert initial == sorted(initial) and set(listed) <= {str(i) for i in initial}


def blocked_and_hit(mass: float, **extra):
    return run_system(
        SYSTEMS / "experiment3.ssd",
        stop_time=2.0,
        parameters={"arm.tip_mass": mass, "strain_gauge.noise_std": 0.0, **extra},
        outputs=[
            "arm.tip_angle",
            "arm.coupling_torque",
            "motor.motor_angle",
            "algebraic.mass_estimate",
            "least_squares.mass_estimate",
        ],
    )


@pytest.mark.integration
@pytest.mark.parametrize("mass", MASSES)
def test_link_frequency_at_the_horizontal_is_sqrt_c_over_m_l2(mass):
    r = blocked_and_hit(mass)
    after = r.time > 0.25
    t, y = r.time[after], r["arm.tip_angle"][after]
    y = y - np.mean(y)
    rising = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    crossings = t[rising] - y[rising] * (t[rising + 1] - t[rising]) / (y[rising + 1] - y[rising])
    measured = (len(crossings) - 1) / (crossings[-1] - crossings[0])
    assert measured == pytest.approx(math.sqrt(C / (mass * L * L)) / (2 * math.pi), rel=0.005)
    assert np.all(r["motor.motor_angle"] == 0.0)  # blocked exactly


def noise_free(system: str, mass: float, stop: float = 2.0):
    return run_system(
        SYSTEMS / system,
        stop_time=stop,
        parameters={
            "arm.tip_mass": mass,
            "encoder.pulses_per_revolution": IDEAL_ENCODER,
            "strain_gauge.noise_std": 0.0,
            "strain_gauge.offset": 0.0,
        },
        outputs=["algebraic.mass_estimate", "least_squares.mass_estimate"],
    )


@pytest.mark.integration
@pytest.mark.parametrize("mass", MASSES)
def test_algebraic_identifier_recovers_the_mass_from_noise_free_data_by_0_3_s(mass):
    r = noise_free("experiment1.ssd", mass)
    assert convergence_time(r.time, r["algebraic.mass_estimate"], mass, 0.005) <= 0.3


@pytest.mark.integration
def test_least_squares_converges_with_the_quadrature_encoder_within_2x_of_table_4():
    # type 1, 1.69 kg, default sensors (4096 counts/rev): the paper's LS reaches 10 % at 2.15 s
    r = run_system(
        SYSTEMS / "experiment1.ssd",
        stop_time=5.0,
        seed=0,
        parameters={"arm.tip_mass": 1.69},
        outputs=["least_squares.mass_estimate"],
    )
    assert 2.15 / 2 <= convergence_time(r.time, r["least_squares.mass_estimate"], 1.69, 0.10) <= 2 * 2.15


@pytest.mark.integration
def test_least_squares_on_one_sample_differences_is_biased_to_zero_by_the_encoder():
    # q / Ts² = 383 rad/s² of spikes in θt'' at 4096 counts: the regressor noise biases LS to ~0 kg,
    # even with a noise-free strain gauge; the same data give the mass over ±20 samples
    p = {"strain_gauge.noise_std": 0.0, "least_squares.difference_span": 1}
    r = run_system(SYSTEMS / "experiment1.ssd", stop_time=2.5, parameters=p, outputs=["least_squares.mass_estimate"])
    assert abs(r.at("least_squares.mass_estimate", 2.5)) < 0.1 * 1.69
    p["least_squares.difference_span"] = 20
    r = run_system(SYSTEMS / "experiment1.ssd", stop_time=2.5, parameters=p, outputs=["least_squares.mass_estimate"])
    assert r.at("least_squares.mass_estimate", 2.5) == pytest.approx(1.69, rel=0.05)


@pytest.mark.integration
def test_type_3_as_shipped_is_identified_from_the_hit():
    """experiment3.ssd binds identify_from to the hit: nothing weighs the arm at rest before it."""
    ids = ("algebraic", "least_squares", "filtered_least_squares")
    r = run_system(
        SYSTEMS / "experiment3.ssd",
        stop_time=1.0,
        seed=0,
        parameters={"arm.tip_mass": 2.93},
        outputs=[f"{i}.mass_estimate" for i in ids] + ["algebraic.time_since_reset"],
    )
    before = r.time < 0.2 - 1e-9
    for i in ids:
        assert np.all(r[f"{i}.mass_estimate"][before] == 0.0)  # no sample taken before the hit
    assert r.at("algebraic.time_since_reset", 0.5) == pytest.approx(0.3, abs=0.003)
    # Table 2, type 3, 10 %: 0.022-0.048 s in the paper; from the hit here
    assert convergence_time(r.time, r["algebraic.mass_estimate"], 2.93, 0.10) - 0.2 < 2 * 0.048


# The report's default-noise medians (flexfmu report paper-b, 20 seeds; README), held with 3 seeds:
# algebraic to 5 % (types 1, 2) and least squares to 10 %, within 0.1 s.
REPORTED = {
    (1, 1.150): (0.75, 1.84),
    (1, 1.690): (0.73, 1.86),
    (1, 2.930): (0.67, 1.84),
    (2, 1.150): (0.47, 1.55),
    (2, 1.690): (0.49, 1.52),
    (2, 2.930): (0.34, 1.53),
}


@pytest.mark.integration
@pytest.mark.parametrize("experiment,mass", sorted(REPORTED))
def test_table_2_and_4_numbers_hold(experiment, mass):
    times = []
    for seed in range(3):
        r = run_system(
            SYSTEMS / f"experiment{experiment}.ssd",
            stop_time=5.0,
            seed=seed,
            parameters={"arm.tip_mass": mass},
            outputs=["algebraic.mass_estimate", "least_squares.mass_estimate"],
        )
        times.append(
            (
                convergence_time(r.time, r["algebraic.mass_estimate"], mass, 0.05),
                convergence_time(r.time, r["least_squares.mass_estimate"], mass, 0.10),
            )
        )
    algebraic, least_squares = np.median(times, axis=0)
    assert algebraic <= 0.84  # the paper's claim, beaten in every type 1-2 case
    assert algebraic == pytest.approx(REPORTED[experiment, mass][0], abs=0.1)
    assert least_squares == pytest.approx(REPORTED[experiment, mass][1], abs=0.1)


def replay_convergence(r, mass: float, window: int, delta: float) -> tuple[float, float]:
    """First convergence time and its error (%) of an AlgebraicMassIdentifier fed a run's measurements."""
    idf = AlgebraicMassIdentifier()
    idf.window, idf.delta = window, delta
    idf.initialize(0.0)
    for t, theta, gamma in zip(r.time, r["encoder.measured_angle"], r["strain_gauge.measured_value"]):
        idf.motor_angle, idf.coupling_torque = theta, gamma
        idf.update_outputs(t)
        if idf.converged:
            return t, 100 * abs(idf.mass_estimate - mass) / mass
        idf.step(t, 0.002)
    return math.inf, math.nan


@pytest.mark.integration
@pytest.mark.parametrize("mass", MASSES)
def test_table_3_our_convergence_test_within_0_9_s_and_5_percent_the_papers_later(mass):
    ours, papers = [], []
    for seed in range(3):
        r = run_system(
            SYSTEMS / "experiment1.ssd",
            stop_time=1.5,
            seed=seed,
            parameters={"arm.tip_mass": mass},
            outputs=["encoder.measured_angle", "strain_gauge.measured_value", "algebraic.convergence_count"],
        )
        first = r.time[np.argmax(r["algebraic.convergence_count"] > 0)]
        ours.append(replay_convergence(r, mass, 110, 0.02))  # systems/paper_b/convergence_test.ssv
        assert ours[-1][0] == pytest.approx(first)  # the FMU in the system is the model replayed
        papers.append(replay_convergence(r, mass, 150, 0.015))  # the paper's Δ and M
    (t_ours, _), (t_paper, _) = np.median(ours, axis=0), np.median(papers, axis=0)
    assert t_ours <= 0.9 and max(e for _, e in ours) < 5.0  # Table 3's claims
    assert t_paper > t_ours + 0.05  # the paper's test waits longer on our identifier (0.91-1.00 s)


@pytest.mark.integration
def test_pick_and_place_mass_step_is_tracked_within_5_percent_in_under_1_5_s():
    r = run_system(
        SYSTEMS / "pick_and_place.ssd",
        seed=4,
        outputs=["arm.actual_tip_mass", "algebraic.mass_estimate", "algebraic.convergence_count"],
    )
    change = r.time[np.argmax(r["arm.actual_tip_mass"] > 2.0)]
    assert change == pytest.approx(3.0)
    before = r.time < change
    assert convergence_time(r.time[before], r["algebraic.mass_estimate"][before], 1.69, 0.05) < change
    after = ~before
    t_track = convergence_time(r.time[after], r["algebraic.mass_estimate"][after], 2.93, 0.05) - change
    assert t_track < 1.5
    assert r["algebraic.convergence_count"][-1] >= 3  # it reset and converged again


@pytest.mark.integration  # 300,000 identifier steps: out of the inner loop
def test_algebraic_identifier_stays_finite_for_600_s_with_and_without_resetting():
    rng = np.random.default_rng(0)
    for resetting in (True, False):
        idf = AlgebraicMassIdentifier()
        idf.resetting = resetting
        idf.initialize(0.0)
        worst = 0.0
        for k in range(300_000):
            t = k * 0.002
            theta = math.radians(45) + 0.05 * math.sin(3 * t)  # a tip motion and the torque eq. 1 asks for
            gamma = 1.69 * (L * L * -0.45 * math.sin(3 * t) + G * L * math.cos(theta)) + 0.2 * 0.15 * math.cos(3 * t)
            idf.motor_angle = theta + gamma / C
            idf.coupling_torque = gamma + rng.normal(0, 0.05)
            idf.update_outputs(t)
            worst = max(worst, abs(idf.mass_estimate), idf.time_since_reset)
            idf.step(t, 0.002)
        assert math.isfinite(worst) and idf.time_since_reset <= idf.max_window
        assert idf.mass_estimate == pytest.approx(1.69, rel=0.05)


def test_trajectory_types():
    tr = Trajectory()
    tr.initialize(0.0)
    assert tr.command_at(0.0)[0] == pytest.approx(math.pi / 2)
    assert tr.command_at(1.0)[0] == pytest.approx(math.pi / 2 - math.pi / 4 * (4 / 8 - 3 / 16))
    assert tr.command_at(2.5)[0] == pytest.approx(math.pi / 4)
    tr.experiment = 2
    assert [tr.command_at(t)[0] for t in (0.0, 2.0, 4.0)] == pytest.approx([math.pi / 2, math.pi / 4, math.pi / 2])
    tr.experiment = 3
    assert tr.command_at(0.205) == (0.0, 2.0) and tr.command_at(0.25) == (0.0, 0.0)


def test_motor_servo_tracks_under_load_and_blocks_exactly():
    mot = MotorServo()
    mot.angle_command, mot.load_torque = 1.0, 20.0
    mot.initialize(0.0)
    mot.angle_command = 1.1
    for k in range(1000):
        mot.step(k * 0.002, 0.002)
    assert mot.motor_angle == pytest.approx(1.1, abs=1e-4)
    mot.blocked = True
    mot.initialize(0.0)
    mot.step(0.0, 0.002)
    assert mot.motor_angle == 0.0


def test_identifiers_reject_bad_parameters():
    idf = LeastSquaresMassIdentifier()
    idf.cutoff_frequency = 300.0
    with pytest.raises(ValueError, match="Nyquist frequency 250 Hz"):
        idf.initialize(0.0)
    alg = AlgebraicMassIdentifier()
    alg.window = 1
    with pytest.raises(ValueError, match="window"):
        alg.initialize(0.0)
