"""Paper A: the flexible arm with a pendulum payload, the vision delay, the frequency-shaped LQG."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import detrend, find_peaks

from flexfmu import run_system
from flexfmu.control.lqg import (
    Weights,
    closed_loop,
    delay_range,
    design,
    open_loop_pendulum_hz,
    pendulum_root,
    step_metrics,
)
from flexfmu.physics.flexible_arm import DEFAULT_ARM, TARGET_HZ, fit_arm, locked_frequencies, scaled_arm
from flexfmu.reports.paper_a_lqg import FIRST_TUNING as BEFORE
from flexfmu.reports.paper_a_lqg import SENSOR_NOISE
from flexfmu.ssp import ssd_writer as ssd

SYSTEMS = Path(__file__).parent.parent / "systems" / "paper_a"


def length(hz: float) -> float:
    return 9.81 / (2 * math.pi * hz) ** 2


def test_fit_reaches_the_locked_modes_and_matches_the_defaults():
    fitted = fit_arm()
    assert locked_frequencies(fitted) == pytest.approx(TARGET_HZ, rel=1e-6)
    assert fitted.hub_inertia == pytest.approx(DEFAULT_ARM.hub_inertia, rel=1e-6)
    assert fitted.pad_mass == pytest.approx(DEFAULT_ARM.pad_mass, rel=1e-6)
    assert fitted.pad_inertia == pytest.approx(DEFAULT_ARM.pad_inertia, rel=1e-6)


def spectrum_peaks(time: np.ndarray, y: np.ndarray, dt: float) -> list[float]:
    y = detrend(y)
    Y = np.abs(np.fft.rfft(y * np.hanning(len(y))))
    f = np.fft.rfftfreq(len(y), dt)
    peaks, _ = find_peaks(np.log(Y + 1e-300), prominence=2)
    out = []
    for i in peaks:  # parabolic interpolation of the log spectrum
        a, b, c = np.log(Y[i - 1 : i + 2])
        out.append(f[i] + 0.5 * (a - c) / (a - 2 * b + c) * (f[1] - f[0]))
    return out


def impulse_response(tmp_path: Path, fmus: dict, **arm) -> tuple[np.ndarray, np.ndarray]:
    path = ssd.write(
        tmp_path / "impulse.ssd",
        [
            # a small kick: the free pendulum's cubic terms would add intermodulation lines (3 f1, 2 f1 + f2, ...)
            ssd.component(
                "kick", fmus["Scenario"], "1/60", table="0 0; 0.5 0; 0.5 0.01; 0.5333333333 0.01; 0.5333333333 0"
            ),
            ssd.component("arm", fmus["PendulumArm"], "1/60", **arm),
        ],
        ["kick.signal_1->arm.hub_torque"],
        stop=40.0,
    )
    r = run_system(path, outputs=["arm.payload_position"])
    keep = r.time > 1.0
    return r.time[keep], r["arm.payload_position"][keep]


def test_modal_frequencies_identified_from_the_fmus_impulse_response(tmp_path, project_fmus):
    t, y = impulse_response(tmp_path, project_fmus, pendulum_locked=True, release_angle=0.0)
    peaks = [f for f in spectrum_peaks(t, y, 1 / 60) if f < 15]
    assert len(peaks) == 3
    assert peaks == pytest.approx(TARGET_HZ, rel=0.02)


@pytest.mark.parametrize("hz", [1.5, 2.0, 2.5])
def test_free_pendulum_adds_one_mode_between_1_5_and_2_7_hz(tmp_path, project_fmus, hz):
    t, y = impulse_response(
        tmp_path, project_fmus, pendulum_locked=False, release_angle=0.0, pendulum_length=length(hz)
    )
    peaks = [f for f in spectrum_peaks(t, y, 1 / 60) if f < 15]
    assert len(peaks) == 4
    extra = [f for f in peaks if min(abs(f - g) / g for g in TARGET_HZ) > 0.05]
    assert len(extra) == 1 and 1.5 <= extra[0] <= 2.7
    assert extra[0] == pytest.approx(open_loop_pendulum_hz(length(hz)), rel=0.01)
    assert 1.05 < extra[0] / hz < 1.09  # the coupled mode sits above sqrt(g/l): the pivot moves
    others = sorted(set(peaks) - set(extra))
    assert others == pytest.approx(TARGET_HZ, rel=0.03)  # the arm's modes move only slightly


def test_vision_delay_is_exactly_30_ms(project_fmus):
    r = run_system(
        SYSTEMS / "step_rigid.ssd",
        stop_time=3.0,
        parameters={"vision_position.noise_std": 0.0},
        outputs=["arm.payload_position", "vision_position.measured_value"],
    )
    t, true, seen = r.time, r["arm.payload_position"], r["vision_position.measured_value"]
    assert np.all(np.isclose(np.diff(t), 1 / 300))  # recorded on every tick of the vision sensor
    moving = t > 1.2
    for ti, yi in zip(t[moving], seen[moving]):
        sample = math.floor((ti - 0.03) * 60 + 1e-6) / 60  # the latest frame that has arrived
        assert yi == true[np.argmin(np.abs(t - sample))]


def test_rigid_design_is_stable_on_the_rigid_plant_with_the_delay():
    poles = closed_loop(design(None), None).poles()
    assert np.max(poles.real) < -0.1


@pytest.mark.parametrize("system", ["step_rigid", "step_dynamic"])
def test_step_response_of_the_payload_position(project_fmus, system):
    r = run_system(SYSTEMS / f"{system}.ssd", outputs=["arm.payload_position", "controller.hub_torque"])
    after = r.time >= 1.0
    m = step_metrics(r.time[after] - 1.0, r["arm.payload_position"][after], 0.1)
    assert m["overshoot_percent"] <= 5.0
    assert 1.5 <= m["rise_time"] <= 2.5
    assert abs(r.at("arm.payload_position", 8.0) - 0.1) < 0.003


@pytest.mark.parametrize("hz", [1.5, 2.0, 2.5])
def test_dynamic_design_damps_the_pendulum_at_least_5_percent(hz):
    cl = closed_loop(design(length(hz)), length(hz))
    root = pendulum_root(cl, length(hz))
    assert -root.real / abs(root) >= 0.05
    assert np.max(cl.poles().real) < 0


def test_short_pendulums_spend_their_noise_margin_on_damping():
    # the estimator's bob force noise goes from the long to the short value between 2.0 and 2.5 Hz
    w = Weights()
    assert w.bob_force_noise_for(length(1.5)) == w.bob_force_noise_for(length(2.0)) == 0.015
    assert w.bob_force_noise_for(length(2.25)) == pytest.approx(0.02)
    assert w.bob_force_noise_for(length(2.5)) == w.bob_force_noise_for(length(3.0)) == pytest.approx(0.025)
    zeta, rms = {}, {}
    for name, weights in (("scheduled", w), ("flat", Weights(short_bob_force_noise=0.015))):
        d = design(length(2.5), weights)
        cl = closed_loop(d, length(2.5))
        root = pendulum_root(cl, length(2.5))
        zeta[name] = -root.real / abs(root)
        rms[name] = np.linalg.norm(cl.payload_noise_rms(d, SENSOR_NOISE))
    assert zeta["scheduled"] >= 0.072 and zeta["flat"] < 0.067  # 7.4 % against 6.5 %
    assert rms["flat"] < rms["scheduled"] <= 0.0006  # the price: 0.50 -> 0.54 mm


@pytest.mark.parametrize("hz", [1.5, 1.75, 2.0, 2.25, 2.5])
def test_dynamic_design_leaves_at_most_0_6_mm_rms_of_payload_noise(hz):
    ours = closed_loop(design(length(hz)), length(hz))
    assert np.linalg.norm(ours.payload_noise_rms(design(length(hz)), SENSOR_NOISE)) <= 0.0006
    if hz == 1.5:  # trusting the vision orientation at its own 5 mrad, the orientation noise dominated
        trusting = design(length(hz), Weights(dynamic_orientation_noise=0.005))
        rms = closed_loop(trusting, length(hz)).payload_noise_rms(trusting, SENSOR_NOISE)
        assert np.linalg.norm(rms) > 0.0008 and rms[1] == max(rms)
    if hz in (1.5, 2.5):  # the first tuning let the hub-rate noise wander the payload by several mm
        d = design(length(hz), BEFORE)
        assert closed_loop(d, length(hz)).payload_noise_rms(d, SENSOR_NOISE)[2] > 0.005


def test_less_torque_process_noise_trades_the_sensor_noise_against_an_arm_off_the_model():
    # the estimator that trusts its torque model more passes less sensor noise to the payload and the
    # pendulum, and loses the arm 5 % off the design model (report paper-a-lqg's trade-off table)
    off = scaled_arm({"hub_inertia": 1.05, "bending_stiffness": 0.95, "pad_mass": 1.05})
    hz = 2.5
    ours, trusting = design(length(hz)), design(length(hz), Weights(torque_noise=0.005))
    mine, theirs = closed_loop(ours, length(hz)), closed_loop(trusting, length(hz))
    assert np.linalg.norm(theirs.payload_noise_rms(trusting, SENSOR_NOISE)) < 0.95 * np.linalg.norm(
        mine.payload_noise_rms(ours, SENSOR_NOISE)
    )
    assert np.linalg.norm(theirs.pendulum_noise_rms(trusting, SENSOR_NOISE)) < 0.9 * np.linalg.norm(
        mine.pendulum_noise_rms(ours, SENSOR_NOISE)
    )
    assert np.max(closed_loop(ours, length(hz), arm=off).poles().real) < -0.15
    assert np.max(closed_loop(trusting, length(hz), arm=off).poles().real) > 0


def test_payload_noise_rms_agrees_with_a_simulated_loop():
    d = design(length(1.5), BEFORE)  # the noisy one: its RMS is well above the estimate's spread
    cl = closed_loop(d, length(1.5))
    predicted = np.linalg.norm(cl.payload_noise_rms(d, SENSOR_NOISE))
    rng = np.random.default_rng(7)
    ie = cl._estimate_start(d)
    z, y = np.zeros(cl.M.shape[0]), []
    for _ in range(120_000):  # 2000 s at 60 Hz
        y.append(cl.payload_position @ z)
        z = cl.M @ z
        z[ie : ie + d.n_estimator] += d.L @ (rng.normal(size=3) * SENSOR_NOISE)
    assert np.sqrt(np.mean(np.square(y[6000:]))) == pytest.approx(predicted, rel=0.1)


def test_dynamic_step_rises_in_2_s_through_the_prefilter_without_overshoot():
    cl = closed_loop(design(length(2.0)), length(2.0))
    y, _ = cl.step(0.1, 900)
    m = step_metrics(np.arange(900) / 60, y, 0.1)
    assert 1.5 <= m["rise_time"] <= 2.5 and m["overshoot_percent"] < 1.0
    no_prefilter = design(length(2.0), Weights(reference_filter_hz=0.0))
    y, _ = closed_loop(no_prefilter, length(2.0)).step(0.1, 900)
    assert step_metrics(np.arange(900) / 60, y, 0.1)["rise_time"] < 0.75  # the stiff loop alone


def test_the_delay_in_the_estimator_gives_the_dynamic_designs_their_delay_margin():
    for hz in (None, 1.5, 2.0, 2.5):
        plant = None if hz is None else length(hz)
        low, high = delay_range(design(plant), plant)
        assert low == 0 and high >= 3  # ours: from no delay to at least 50 ms
    paper = Weights(model_vision_delay=False)
    unmodelled = design(length(2.5), paper)
    assert unmodelled.n_estimator == unmodelled.n_plant  # no delay states
    assert delay_range(unmodelled, length(2.5)) == (0, 2)  # the 30 ms and not a sample more
    assert delay_range(design(None, paper), None)[1] >= 12  # the rigid design does without, as the paper's
    first = dataclasses.replace(BEFORE, model_vision_delay=False)
    growth = [np.max(closed_loop(design(length(hz), first), length(hz)).poles().real) for hz in (2.0, 2.5)]
    assert growth == pytest.approx([0.18, 0.30], abs=0.01)  # the first tuning, as issue 15 measured it


@pytest.mark.parametrize("hz", [1.5, 2.0, 2.5])
def test_without_the_delay_in_the_estimator_a_design_10_percent_off_goes_unstable(hz):
    # the paper's sensitivity result, with its estimator; ours keeps the same plant well damped
    paper = design(length(hz), Weights(model_vision_delay=False))
    assert np.max(closed_loop(paper, length(1.1 * hz)).poles().real) > 0
    assert np.max(closed_loop(paper, length(hz)).poles().real) < 0
    assert np.max(closed_loop(design(length(hz)), length(1.1 * hz)).poles().real) < -0.1


def test_co_simulated_the_paper_s_unmodelled_delay_leaves_a_pendulum_10_percent_off_swinging(project_fmus):
    # the 2.0 Hz design alone in the bank, on a 2.2 Hz pendulum: +0.002 1/s by the linear analysis with the
    # paper's estimator, so after 25 s its pendulum still swings at degrees where ours has damped it
    swing = {}
    for modelled in (True, False):
        r = run_system(
            SYSTEMS / "pendulum_release.ssd",
            stop_time=30.0,
            seed=0,
            parameters={
                "arm.pendulum_length": length(2.2),
                "controller.design_lengths": f"{length(2.0):.5f}",
                "controller.design_length": length(2.0),
                "controller.delay_in_estimator": modelled,
            },
            outputs=["arm.pendulum_angle"],
        )
        swing[modelled] = np.degrees(np.max(np.abs(r["arm.pendulum_angle"][r.time > 25.0])))
    assert swing[True] < 5.0 and swing[False] > 8.0


def test_delay_samples_of_the_closed_loop_are_the_sensor_delay():
    # at 2 samples the loop is the nominal one; with more, a pole grows towards instability
    d = design(length(2.0))
    nominal = closed_loop(d, length(2.0))
    assert np.max(closed_loop(d, length(2.0), vision_delay_samples=2).poles().real) == pytest.approx(
        np.max(nominal.poles().real)
    )
    assert np.max(closed_loop(d, length(2.0), vision_delay_samples=6).poles().real) > 0


def test_released_pendulum_is_damped_within_5_degrees_in_3_s(project_fmus):
    r = run_system(SYSTEMS / "pendulum_release.ssd", outputs=["arm.pendulum_angle", "arm.payload_position"])
    phi = np.degrees(np.abs(r["arm.pendulum_angle"]))
    after = r.time > 1.0
    last_out = r.time[after][phi[after] > 5][-1]
    assert last_out - 1.0 <= 3.0
    assert np.max(np.abs(r["arm.payload_position"][r.time > 4.0])) < 0.005


def test_rigid_design_leaves_a_free_pendulum_lightly_damped():
    d = design(None)
    for hz in (2.5, 2.0, 1.5, 1.0):
        root = pendulum_root(closed_loop(d, length(hz)), length(hz))
        assert 0 < -root.real / abs(root) < 0.03


def test_faster_rigid_design_goes_unstable_near_1_hz():
    fast = design(None, Weights(payload_position=0.03))
    assert np.max(closed_loop(fast, length(2.0)).poles().real) < 0
    assert np.max(closed_loop(fast, length(0.9)).poles().real) > 0


def test_design_switch_is_bumpless(tmp_path, project_fmus):
    """Rigid design first, the dynamic one from 2 s on (as a supervisor would switch it)."""
    text = (SYSTEMS / "pendulum_release.ssd").read_text().replace("../../build", str(SYSTEMS.parent.parent / "build"))
    text = text.replace(
        "    </ssd:Annotations>\n  </ssd:System>",
        '      <ssc:Annotation type="org.flexfmu"><fx:Events>'
        '<fx:Set time="2.0" variable="controller.design_length" value="0.0621"/></fx:Events>'
        "</ssc:Annotation>\n    </ssd:Annotations>\n  </ssd:System>",
    )
    assert "fx:Events" in text
    for name in ("vision_position", "vision_orientation", "hub_rate_sensor"):
        text = text.replace(f'source="{name}.ssv"', f'source="{SYSTEMS / (name + ".ssv")}"')
    path = tmp_path / "switch.ssd"
    path.write_text(text)

    def torque_steps(bump_time_constant: float) -> tuple[float, float, float]:
        s = run_system(
            path,
            stop_time=3.0,
            parameters={
                "controller.design_length": 0.0,
                "controller.design_selection": "nearest",
                "controller.bump_time_constant": bump_time_constant,
            },
            outputs=["controller.hub_torque", "controller.active_design_length"],
        )
        switched = int(np.argmax(s["controller.active_design_length"] > 0))
        assert s.time[switched] == pytest.approx(2.0)
        assert s["controller.active_design_length"][switched] == pytest.approx(0.06212)
        frames = np.isclose(s.time * 60, np.round(s.time * 60), atol=1e-6)  # the controller's samples
        t, u = s.time[frames], s["controller.hub_torque"][frames]
        k = int(np.argmin(np.abs(t - 2.0)))
        usual = np.abs(np.diff(u[(t > 1.5) & (t < 2.0 - 1e-9)])).max()
        return abs(u[k] - u[k - 1]), np.abs(np.diff(u[k - 1 : k + 3])).max(), usual

    at_switch, after, usual = torque_steps(0.3)
    assert at_switch <= 1.5 * usual  # the switching sample moves no more than the usual sample-to-sample
    _, after_without, _ = torque_steps(0.0)  # without the decaying difference the new design's torque jumps
    assert after < 0.7 * after_without


def test_rigid_controller_with_a_free_pendulum_near_1_hz_diverges_as_predicted(project_fmus):
    r = run_system(SYSTEMS / "rigid_controller_free_pendulum.ssd", outputs=["arm.pendulum_angle"])
    t, phi = r.time, r["arm.pendulum_angle"]
    early, late = np.abs(phi[(t > 2) & (t < 7)]).max(), np.abs(phi[(t > 25) & (t < 30)]).max()
    assert late > 3 * early
    measured = math.log(late / early) / 23.0
    predicted = pendulum_root(closed_loop(design(None, Weights(payload_position=0.03)), length(0.9)), length(0.9)).real
    assert measured == pytest.approx(predicted, rel=0.3)


def test_lqg_report_writes_figures_tables_and_json(tmp_path, project_fmus):
    import json

    from flexfmu.cli import main

    assert main(["report", "paper-a-lqg", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "report.md").read_text()
    for heading in ("## Fig. 8", "## Fig. 9", "## Fig. 10", "## Mismatch"):
        assert heading in text
    for fig in ("fig8_step.png", "fig9_release.png", "fig10_locus.png"):
        assert (tmp_path / fig).read_bytes()[:4] == b"\x89PNG"
    data = json.loads((tmp_path / "paper_a_lqg.json").read_text())
    assert data["step"]["step_rigid"]["overshoot_percent"] <= 5
    assert data["release"]["closed_loop_pendulum_damping"] >= 0.05
    assert data["release"]["open_loop_within_5_deg_s"] > 10 * data["release"]["within_5_deg_after_release_s"]
    assert data["divergence"]["amplitude_25_30_s_deg"] > 3 * data["divergence"]["amplitude_2_7_s_deg"]


def test_robust_selection_takes_the_design_at_or_just_above_the_estimated_frequency():
    from flexfmu.models import LqgController

    def selected_hz(selection: str, hz: float) -> float:
        c = LqgController()
        c.design_selection = selection
        c.initialize(0.0)
        return math.sqrt(9.81 / c._select(length(hz))) / (2 * math.pi)

    assert selected_hz("nearest", 2.405) == pytest.approx(2.375, abs=1e-3)
    for hz in (1.55, 2.0, 2.405, 2.44):  # a design below the pendulum loses its damping: at or above, a step at most
        assert hz <= selected_hz("robust", hz) <= hz + 0.0626
    assert selected_hz("robust", 1.4) == pytest.approx(1.5, abs=1e-3)  # beyond the bank, its end
    assert selected_hz("robust", 2.7) == pytest.approx(2.5, abs=1e-3)
    c = LqgController()
    c.design_selection = "closest"
    with pytest.raises(ValueError, match="design_selection.*'robust' or 'nearest'"):
        c.initialize(0.0)


def _swap_on_a_swinging_pendulum(hz: float, handover_time: float, handover_ramp: float = 0.0) -> dict[str, float]:
    """Plain models, no sensor noise: the pendulum free from 45 deg under the rigid design, the
    dynamic design for it switched in 1.3 s later (as the filter bank does)."""
    from flexfmu.models import LqgController, PendulumArm, Sensor
    from flexfmu.models.pendulum_loop import PendulumLoop

    pendulum_length = length(hz)
    arm = PendulumArm()
    arm.pendulum_length, arm.pendulum_locked = pendulum_length, False
    controller = LqgController()
    controller.design_lengths, controller.design_selection = repr(pendulum_length), "nearest"
    controller.handover_time, controller.handover_ramp = handover_time, handover_ramp
    sensors = [Sensor() for _ in range(3)]
    for sensor, delay in zip(sensors, (0.03, 0.03, 0.0)):
        sensor.sample_period, sensor.delay, sensor.noise_std = 1 / 60, delay, 0.0
    loop = PendulumLoop(arm, *sensors, controller)
    loop.initialize()
    swap, t, payload, pendulum, estimate = 1.3, [], [], [], {}

    def sample(now: float) -> None:
        if now >= swap - 1e-9 and not controller.design_length:
            controller.design_length = pendulum_length
            controller.update_outputs(now)
            d = controller._bank[controller.active_design_length]
            estimate["phi"] = controller._pending[1]["xhat"][d.coordinates.index("phi")]
            estimate["true"] = arm.pendulum_angle
        t.append(now)
        payload.append(arm.payload_position)
        pendulum.append(arm.pendulum_angle)

    loop.run(swap + 6.0, sample)
    t, payload = np.array(t), 1000 * np.abs(payload)
    outside = t[np.degrees(np.abs(pendulum)) > 5]
    return {
        "estimate_error_deg": math.degrees(abs(estimate["phi"] - estimate["true"])),
        "swing_deg": math.degrees(abs(estimate["true"])),
        "throw_mm": payload[t < swap + 3].max(),
        "after_mm": payload[t >= swap + 3].max(),
        "within_5_deg": outside[-1] - swap,
    }


def test_a_handover_gives_the_new_design_the_swing_and_the_payload_pays_for_it():
    """handover_time: the new design's estimator replayed over the last 0.5 s finds much of the swing
    that the carried estimate leaves at zero; the pendulum settles sooner and the payload from the
    swap + 3 s is smaller, but the design acts at once on the swing and throws the payload further."""
    carried, handed = _swap_on_a_swinging_pendulum(1.5, 0.0), _swap_on_a_swinging_pendulum(1.5, 0.5)
    assert carried["swing_deg"] > 20  # still swinging hard 1.3 s after the release
    # the carry starts the pendulum at zero: one measurement update at the switch moves it little
    assert carried["estimate_error_deg"] > 0.9 * carried["swing_deg"]
    assert handed["estimate_error_deg"] < 0.6 * carried["estimate_error_deg"]
    assert handed["within_5_deg"] < carried["within_5_deg"] - 0.3
    assert handed["after_mm"] < 0.6 * carried["after_mm"]
    assert handed["throw_mm"] > 1.2 * carried["throw_mm"]
    ramped = _swap_on_a_swinging_pendulum(1.5, 0.5, handover_ramp=1.0)  # the pendulum feedback rising over 1 s
    assert ramped["throw_mm"] < 0.9 * handed["throw_mm"]
