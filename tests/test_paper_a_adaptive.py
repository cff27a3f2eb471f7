"""Paper A's self-tuning regulator: ESPRIT, the critical region, the supervisor and its systems."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from flexfmu import run_system
from flexfmu.control import adaptation
from flexfmu.control.esprit import esprit

SYSTEMS = Path(__file__).parent.parent / "systems" / "paper_a"
T = 1 / 60


def two_modes(noise: float, seed: int = 0) -> np.ndarray:
    t = np.arange(120) * T
    rng = np.random.default_rng(seed)

    def mode(f, z, a, ph):
        w = 2 * math.pi * f
        return a * np.exp(-z * w * t) * np.cos(w * math.sqrt(1 - z * z) * t + ph)

    y = np.column_stack(
        [
            mode(2.0, 0.01, 1, 0) + mode(0.6, 0.2, 2, 1),
            mode(2.0, 0.01, 0.5, 1) + mode(0.6, 0.2, 1, 0),
            mode(2.0, 0.01, 0.3, 2),
        ]
    )
    return y + rng.normal(0, noise, y.shape)


@pytest.mark.parametrize("seed", range(5))
def test_esprit_recovers_frequency_and_damping_from_noisy_data(seed):
    r = esprit(two_modes(0.01, seed), None, T)
    light = r.in_region(1.5, 2.5, 0.05, min_share=0.15)
    assert len(light) == 1
    assert r.shares.sum() == pytest.approx(1.0, rel=1e-4)  # pairs split their energy evenly, to rounding
    assert light[0].imag / (2 * math.pi) == pytest.approx(2.0, rel=0.01)
    assert -light[0].real / abs(light[0]) == pytest.approx(0.01, abs=0.005)


@pytest.mark.parametrize("rule", ["gap", "floor"])
@pytest.mark.parametrize("noise", [0.003, 0.01, 0.03])
def test_order_selection_finds_the_two_modes(noise, rule):
    """Two modes are order 4; removing the window's mean adds a constant (a real pole at s = 0),
    which may rightly count as a fifth state. With 20 block rows (a 60 x 101 Hankel matrix): with the
    identifier's 30 (90 x 91, nearly square, whose noise singular values spread wider) the floor rule
    counts 16 here at every noise level (the gap rule still 5); the share test then keeps the extra poles from counting as detections."""
    r = esprit(two_modes(noise), None, T, rows=20, rule=rule)
    assert r.order in (4, 5)
    oscillatory = r.poles[r.poles.imag > 0.5]
    assert sorted(np.round(oscillatory.imag / (2 * math.pi), 1)) == [0.6, 2.0]


def test_critical_region_constants_are_derived_from_the_model():
    assert adaptation.critical_region() == (
        adaptation.REGION_F_MIN,
        adaptation.REGION_F_MAX,
        adaptation.REGION_ZETA_MIN,
        adaptation.REGION_ZETA_MAX,
    )


def test_eq_13_table_maps_the_rigid_design_root_back_to_the_length():
    for row in adaptation.rigid_design_roots()[5:-5:7]:
        assert adaptation.length_from_pole(row[2]) == pytest.approx(row[1], rel=1e-3)


OUTPUTS = [
    "arm.pendulum_angle",
    "arm.payload_position",
    "supervisor.adapted",
    "supervisor.pendulum_length_estimate",
    "supervisor.identified_frequency",
    "esprit.detected",
]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_no_adaptation_on_the_rigid_payload_under_an_impulse(project_fmus, seed):
    r = run_system(SYSTEMS / "adaptive_disturbance.ssd", stop_time=4.0, seed=seed, outputs=OUTPUTS)
    assert not np.any(r["supervisor.adapted"])
    assert np.max(np.abs(r["arm.payload_position"])) > 0.002  # the impulse did move the payload


def test_hanging_pendulum_is_left_alone_until_an_impulse_excites_it(project_fmus):
    r = run_system(SYSTEMS / "adaptive_disturbance.ssd", outputs=OUTPUTS)
    t = r.time
    adapted = t[np.argmax(r["supervisor.adapted"] > 0)] if np.any(r["supervisor.adapted"]) else math.inf
    # not after the first impulse, nor at the release; after the second one, once the pendulum's mode carries
    # enough of the window's energy (the arm's own response to the impulse decays first)
    assert 7.0 < adapted < 13.0
    assert r["supervisor.identified_frequency"][-1] == pytest.approx(2.117, rel=0.05)  # small swing


def test_drop_is_detected_identified_and_damped(project_fmus):
    r = run_system(SYSTEMS / "adaptive_drop.ssd", outputs=OUTPUTS)
    t = r.time
    detected = t[(t >= 2.2) & (r["esprit.detected"] > 0)][0]
    assert detected - 2.2 <= 1.5  # the target
    adapted = t[np.argmax(r["supervisor.adapted"] > 0)]
    assert adapted - 2.2 < 2.5
    length = r["supervisor.pendulum_length_estimate"][-1]
    assert math.sqrt(9.81 / length) / (2 * math.pi) == pytest.approx(2.0, rel=0.04)  # target 3 %; seeds scatter
    phi = np.degrees(np.abs(r["arm.pendulum_angle"]))
    assert t[phi > 5][-1] - adapted < 3.0


def test_drop_during_a_slew_is_detected_and_damped_before_the_slew_ends(project_fmus):
    """Fig. 18: the pendulum is let go at 1 s as a 60 cm slew begins (to 5 s)."""
    r = run_system(SYSTEMS / "adaptive_drop_slew.ssd", outputs=OUTPUTS + ["arm.hub_angle"])
    t = r.time
    detected = t[(t >= 1.0) & (r["esprit.detected"] > 0)][0]
    adapted = t[np.argmax(r["supervisor.adapted"] > 0)]
    assert detected - 1.0 <= 1.5 and adapted < 5.0  # identified while slewing
    length = r["supervisor.pendulum_length_estimate"][-1]
    assert math.sqrt(9.81 / length) / (2 * math.pi) == pytest.approx(2.0, rel=0.04)
    phi = np.degrees(np.abs(r["arm.pendulum_angle"]))
    assert t[phi > 5][-1] < 6.0
    assert r["arm.payload_position"][-1] == pytest.approx(0.6, abs=0.01)
    assert np.degrees(np.ptp(r["arm.hub_angle"])) > 25  # 60 cm at the 1.2 m arm's tip


def test_main_job_prints_detection_identification_and_settling(tmp_path, project_fmus, capsys):
    from flexfmu.cli import main

    assert (
        main(
            [
                "run",
                str(SYSTEMS / "adaptive_drop.ssd"),
                "--output",
                str(tmp_path / "r.csv"),
                "--plot",
                str(tmp_path / "r.png"),
                "--signal",
                "arm.pendulum_angle",
                "--signal",
                "esprit.detected",
                "--signal",
                "supervisor.adapted",
                "--signal",
                "supervisor.pendulum_length_estimate",
                "--settle",
                "arm.pendulum_angle=0.0873",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "esprit.detected: first true at" in out and "supervisor.adapted: first true at" in out
    assert "supervisor.pendulum_length_estimate: final 0.0" in out
    assert "arm.pendulum_angle: within ±0.0873 from" in out
    assert (tmp_path / "r.png").read_bytes()[:4] == b"\x89PNG"


def test_adaptive_report_over_frequencies_and_seeds(tmp_path, project_fmus):
    import json

    from flexfmu.cli import main

    # two of the five pendulums (the one between them, the off-model plants at 1.5 Hz), one seed each
    argv = ["report", "paper-a-adaptive", "--out", str(tmp_path), "--seeds", "1", "--workers", "2"]
    assert main([*argv, "--frequencies", "1.75,1.5"]) == 0
    data = json.loads((tmp_path / "paper_a_adaptive.json").read_text())
    assert set(data["frequencies"]) == {"1.5", "1.75"} and data["pendulums"]["off_model"] == [1.5]
    assert data["disturbance"]["runs"] == 1 and data["disturbance"]["false_adaptations"] == 0
    assert 0 < data["disturbance"]["after_the_push"]["delay"]["worst"] < 6.0  # ESPRIT after the push at 7 s
    assert all(s["adapted"]["median"] == 1.0 for s in data["frequencies"].values())
    assert set(data["reference"]) == set(data["frequencies"])
    # without sensor noise the design for the true pendulum settles the payload well within 2 mm
    assert all(s["payload_error_mm"]["median"] < 1.0 for s in data["reference_noise_free"].values())
    # the swap's transient: without sensor noise the payload is within 2 mm from the swap + 3 s (paper A, Fig. 16)
    assert all(s["payload_after_swap_mm"]["median"] < 2.0 for s in data["noise_free"].values())
    slew = data["drop_and_slew"]
    assert slew["slew_cm"] == pytest.approx(60, abs=1) and 25 < slew["hub_sweep_deg"] < 40
    text = (tmp_path / "report.md").read_text()
    assert "## Fig. 18: drop and slew" in text and "from swap + 3 s" in text
    assert "## A plant off the design model" in text and "Between those pendulums" in text
    assert set(data["between"]) == {"1.625"} and "the 3 pendulums from 1.5 to 1.75 Hz" in text
    assert all(s["adapted"]["median"] == 1.0 for by_hz in data["off_model"].values() for s in by_hz.values())
    told, untold = data["relock"]["told"], data["relock"]["not told"]
    assert told["adaptations"]["median"] == 3 and told["rigid_after_catch"]["worst"] < 0.05
    assert told["false_while_held"]["worst"] == 0 and untold["adaptations"]["median"] == 1
    assert "## Re-locking: the pendulum caught and let go again" in text
    fb = data["filter_bank"]  # ESPRIT and the supervisor replaced by the bank of Kalman filters
    assert set(fb["drop"]) == set(data["frequencies"]) and "## The filter bank in ESPRIT's place" in text
    found = [  # as it ships: the let-go found in the data, the identification 1.3 s from just before the alarm
        *fb["drop"].values(),
        *fb["between"].values(),
        *(s for by_hz in fb["off_model"].values() for s in by_hz.values()),
    ]
    assert all(1.3 < s["adaptation_delay"]["worst"] <= 1.5 for s in found)
    assert all(s["frequency_error_percent"]["worst"] < 3.0 for s in found)
    told = [*fb["told"].values(), *fb["told_between"].values()]  # told of the let-go: 1.3 s after it, by design
    assert all(s["adaptation_delay"]["worst"] == pytest.approx(1.3, abs=0.02) for s in told)
    assert fb["slew"]["frequency_error_percent"]["worst"] < 3.0 and fb["told_disturbance"]["adapted"] == 0
    assert fb["disturbance"]["false"]["worst"] == 0 and fb["disturbance"]["delay"]["worst"] < 1.5
    # the estimate handed over at the swap: less left from the swap + 3 s, the payload thrown further first
    carried, handed = fb["drop_noise_free"]["1.5"], fb["handover"]["handed over, 0.5 s"]["noise_free"]["1.5"]
    assert handed["payload_after_swap_mm"]["median"] < 0.6 * carried["payload_after_swap_mm"]["median"]
    assert handed["payload_swap_throw_mm"]["median"] > 1.2 * carried["payload_swap_throw_mm"]["median"]
    assert "| carried over (the default) |" in text
    # the first table: every decided target against ESPRIT, the filter bank as shipped, and told, with verdicts
    targets = text[text.index("## Against the targets") : text.index("## Identification and the pendulum")]
    adaptation = next(line for line in targets.splitlines() if line.startswith("| adaptation after the release"))
    label, esprit_cell, detected_cell, told_cell = adaptation.strip(" |").split(" | ")
    assert "at most 2.7 / 1.5 s" in label and told_cell == "1.30 s: met" and detected_cell.endswith(": met")
    assert esprit_cell.endswith(("met", "missed"))
    worst_run = next(line for line in targets.splitlines() if "the worst run: at most 2.5 mm" in line)
    assert worst_run.split(" | ")[1].endswith("mm")  # ESPRIT's worst run reported, without a verdict
    false = next(line for line in targets.splitlines() if line.startswith("| false adaptations"))
    assert false.count(": met") == 3 and "0 in 1 disturbance runs" in false
    for name in ("filter bank", "filter bank, 1.6 Hz let go", "filter bank, told", "filter bank, told, 1.6 Hz let go"):
        r = data["relock"][name]  # caught, and let go as it was or lengthened: told of the catch, so of its end
        assert r["adaptations"]["median"] == 3 and r["false_while_held"]["worst"] == 0
        assert r["readaptation_delay"]["worst"] == pytest.approx(1.3, abs=0.02)
        assert r["readapted_error_percent"]["worst"] < 3.0
    for fig in ("fig15_singular_values.png", "fig16_drop.png", "fig17_disturbance.png", "fig18_drop_and_slew.png"):
        assert (tmp_path / fig).read_bytes()[:4] == b"\x89PNG"


def test_order_is_capped_so_that_few_block_rows_still_solve():
    r = esprit(np.random.default_rng(1).normal(size=(36, 3)), None, T, rows=6, floor_factor=0.1)
    assert r.order == (6 - 1) * 3 // 2


@pytest.mark.parametrize("reference, rank", [("step", 30), ("random", 30), ("ramp", 2), ("late step", 7)])
def test_complement_projects_out_exactly_the_reference_row_space(reference, rank):
    """A full-rank reference Hankel matrix takes the QR path, a rank-deficient one (a ramp; a step in
    the last samples) the SVD's: either way N spans the complement of U's row space, no more, no less."""
    from flexfmu.control.esprit import complement, hankel

    t = np.arange(120) * T
    u = {
        "step": (t >= 1.0) * 1.0,
        "random": np.random.default_rng(0).normal(size=120),
        "ramp": t,
        "late step": (t >= 1.9) * 1.0,
    }[reference]
    U = hankel((u - u.mean())[:, None], 30)
    N = complement(U)
    assert N.shape == (91, 91 - rank)
    assert np.allclose(N.T @ N, np.eye(91 - rank), atol=1e-12)
    assert np.max(np.abs(U @ N)) < 1e-9 * np.max(np.abs(U))  # orthogonal to every row of U
    if rank == 30:  # and, with U full rank, the projector is the textbook one
        assert np.allclose(N @ N.T, np.eye(91) - U.T @ np.linalg.solve(U @ U.T, U), atol=1e-9)


def test_esprit_under_a_reference_step_finds_the_swing():
    """A 2 Hz swing and a reference step that moves every channel: projected out, the swing is left."""
    t = np.arange(120) * T
    step = (t >= 1.0) * 1.0
    y = two_modes(0.01, 3) + np.outer(step, [0.5, 0.3, 0.1])
    light = esprit(y, step[:, None], T).in_region(1.5, 2.5, 0.05, min_share=0.15)
    assert len(light) == 1 and light[0].imag / (2 * math.pi) == pytest.approx(2.0, rel=0.01)


def test_esprit_measures_a_modes_amplitude_at_the_window_end():
    r = esprit(two_modes(0.001), None, T)
    k = int(np.argmin(np.abs(r.poles.imag / (2 * math.pi) - 2.0)))
    # channel 0 carries the 2 Hz mode with amplitude 1 at t = 0, damped 1 %: at the last sample
    expected = math.exp(-0.01 * 2 * math.pi * 2.0 * 119 * T)
    assert r.amplitudes[k] == pytest.approx(expected, rel=0.03)


def test_a_large_swing_maps_to_a_shorter_pendulum():
    from flexfmu.models.swing_calibration import slowdown_coefficient

    c = slowdown_coefficient()
    f = adaptation.rigid_design_roots()[20, 2]
    linear = adaptation.length_from_pole(f)
    swinging = adaptation.length_from_pole(f, payload_amplitude=0.004, slowdown=c)  # about 35 deg at 2 Hz
    assert swinging < linear
    theta = 0.004 / adaptation.rigid_design_roots()[20, 4]
    # the length goes as 1/f^2 near the root: the observed frequency was raised by 1/(1 - c theta^2)
    assert math.sqrt(linear / swinging) == pytest.approx(1 / (1 - c * theta**2), rel=0.01)


def test_swing_slowdown_is_measured_on_the_nonlinear_models():
    """On the pad the swing slows more than a pendulum from a fixed point (1/16); the one coefficient
    fits every cycle of every pendulum to within 0.3 % of frequency."""
    from flexfmu.models import swing_calibration as swing

    c = swing.slowdown_coefficient()
    assert 1 / 16 < c < 0.12
    roots = adaptation.rigid_design_roots()
    for hz in swing.FREQUENCIES_HZ:
        linear = float(np.interp(hz, roots[:, 0], roots[:, 2]))
        measured = swing.cycles(*swing._swing(adaptation.length_of(hz), math.pi / 4, 0.15, 3.0))
        assert len(measured) >= 3
        for f, amplitude in measured:
            assert math.radians(25) < amplitude < math.radians(45)
            assert f == pytest.approx(linear * (1 - c * amplitude**2), rel=0.003)


@pytest.mark.parametrize("seed", range(3))
def test_noise_level_is_measured_under_the_signal(seed):
    from flexfmu.control.esprit import noise_std

    t = np.arange(120) * T
    rng = np.random.default_rng(seed)
    sigma = np.array([0.001, 0.005, 0.002])
    clean = np.column_stack([0.05 * np.sin(2 * math.pi * 2.5 * t), 0.2 * np.cos(2 * math.pi * 1.5 * t), 0.1 * t])
    estimate = noise_std(clean + rng.normal(0, 1, clean.shape) * sigma)
    assert estimate == pytest.approx(sigma, rel=0.25)


def test_supervisor_identifies_only_from_steady_detections():
    """Growing poles (the window holds the swing's onset) neither count nor break the persistence."""
    from flexfmu.models import Supervisor

    s = Supervisor()
    s.initialize(0.0)
    history = [(True, 1.80, -0.20)] * 4 + [(True, 2.10, -0.01)] * 3 + [(True, 1.9, -0.08)] + [(True, 2.12, 0.005)] * 2
    for k, (detected, f, zeta) in enumerate(history, start=1):
        s.detected, s.critical_frequency, s.critical_damping, s.updates = detected, f, zeta, k
        s.step(k * 0.1, 1 / 60)
        if k < len(history):
            assert not s.adapted
    assert s.adapted
    assert s.identified_frequency == pytest.approx((3 * 2.10 + 2 * 2.12) / 5)


def test_esprit_outputs_are_zero_when_nothing_is_detected():
    """A lightly damped 2 Hz swing, then only noise: the critical pole is reported while detected, and
    0 (not the last value) once the window no longer holds it."""
    from flexfmu.models import EspritIdentifier

    e = EspritIdentifier()
    e.initialize(0.0)
    rng = np.random.default_rng(0)
    seen = []
    for k in range(60 * 8):
        t = k / 60
        swing = 0.01 * math.exp(-0.02 * 2 * math.pi * 2.0 * t) * math.sin(2 * math.pi * 2.0 * t) if t < 3.0 else 0.0
        e.reference = 0.0
        e.payload_position_measured = swing + rng.normal(0, 0.001)
        e.payload_orientation_measured = rng.normal(0, 0.005)
        e.hub_rate_measured = rng.normal(0, 0.002)
        e.step(t, 1 / 60)
        seen.append((t, e.updates, e.detected, e.critical_frequency, e.critical_damping, e.critical_amplitude))
    swinging = [s for s in seen if 2.0 <= s[0] < 3.3]  # the window holds the swing
    assert swinging and all(s[2] and abs(s[3] - 2.0) < 0.05 and s[5] > 0 for s in swinging)
    quiet = [s for s in seen if s[1] > 0 and not s[2]]
    assert len(quiet) > 100 and all(s[3:] == (0.0, 0.0, 0.0) for s in quiet)  # flagged, never stale
    assert seen[-1][1] == (60 * 8 - 120) // 6 + 1  # an update every 6 samples once the window is full


def test_a_plant_off_the_design_model_by_5_percent_is_still_identified_and_damped(project_fmus):
    """Hub inertia +5 %, beam EI -5 %, pad mass +5 %: the designs, eq. 13 and the swing correction all
    come from the fitted arm; at 2.0 Hz the pendulum is still identified within 3 % and damped."""
    r = run_system(
        SYSTEMS / "adaptive_drop.ssd",
        seed=0,
        parameters={
            "arm.pendulum_length": 9.81 / (2 * math.pi * 2.0) ** 2,
            "arm.hub_inertia_factor": 1.05,
            "arm.bending_stiffness_factor": 0.95,
            "arm.pad_mass_factor": 1.05,
        },
        outputs=OUTPUTS,
    )
    t = r.time
    adapted = t[np.argmax(r["supervisor.adapted"] > 0)]
    length = r["supervisor.pendulum_length_estimate"][-1]
    assert math.sqrt(9.81 / length) / (2 * math.pi) == pytest.approx(2.0, rel=0.03)
    phi = np.degrees(np.abs(r["arm.pendulum_angle"]))
    assert t[phi > 5][-1] - adapted < 3.5
    assert np.max(np.abs(r["arm.payload_position"][t >= adapted + 3.0])) < 0.004


def test_a_caught_pendulum_is_held_and_let_go_again_with_its_new_length():
    from flexfmu.models import PendulumArm

    arm = PendulumArm()
    arm.pendulum_length, arm.relocked_length = 9.81 / (2 * math.pi * 2.0) ** 2, 9.81 / (2 * math.pi * 1.6) ** 2
    arm.initialize(0.0)

    def swing(t0: float, seconds: float) -> tuple[np.ndarray, np.ndarray]:
        ts, phi = [], []
        for k in range(int(seconds * 600)):
            arm.step(t0 + k / 600, 1 / 600)
            ts.append(t0 + (k + 1) / 600)
            phi.append(arm.pendulum_angle)
        return np.array(ts), np.array(phi)

    def frequency(ts: np.ndarray, phi: np.ndarray) -> float:
        up = np.nonzero((phi[:-1] < 0) & (phi[1:] >= 0))[0]
        return (len(up) - 1) / (ts[up[-1]] - ts[up[0]])

    arm.pendulum_release = 1.0
    first = frequency(*swing(0.0, 4.0))
    arm.pendulum_lock = 1.0
    ts, phi = swing(4.0, 1.0)
    assert np.all(phi == arm.release_angle)  # held
    arm.pendulum_lock = 0.0
    second = frequency(*swing(5.0, 4.0))
    # the coupled open-loop pendulum sits 5-9 % above sqrt(g/l); the ratio is the lengths'
    assert first / second == pytest.approx(2.0 / 1.6, rel=0.03)


def test_a_changed_pendulum_is_identified_again_without_a_false_adaptation(project_fmus):
    """systems/paper_a/adaptive_length_change.ssd: 2.0 Hz dropped at 2.2 s, caught at 9 s, lengthened to
    1.6 Hz, dropped again at 10 s."""
    r = run_system(
        SYSTEMS / "adaptive_length_change.ssd",
        seed=0,
        outputs=["supervisor.adaptations", "supervisor.pendulum_length_estimate", "arm.pendulum_angle"],
    )
    t, n = r.time, r["supervisor.adaptations"]
    switches = t[np.nonzero(np.diff(n) > 0)[0] + 1]
    assert len(switches) == 2 and switches[0] < 5.0 and 10.0 < switches[1] < 13.0  # none at the catch
    hz = math.sqrt(9.81 / r["supervisor.pendulum_length_estimate"][-1]) / (2 * math.pi)
    assert hz == pytest.approx(1.6, rel=0.07)
    phi = np.degrees(np.abs(r["arm.pendulum_angle"]))
    assert t[phi > 5][-1] < 17.0
    quiet = run_system(
        SYSTEMS / "adaptive_length_change.ssd",
        seed=0,
        parameters={"supervisor.readapt": False},
        outputs=["supervisor.adaptations"],
    )
    assert quiet["supervisor.adaptations"][-1] == 1


def test_supervisor_told_of_a_catch_brings_back_the_rigid_design_and_identifies_afresh():
    from flexfmu.models import Supervisor

    s = Supervisor()
    s.initialize(0.0)
    k = 0

    def update(time, detected=True, f=2.12, zeta=0.005):
        nonlocal k
        k += 1
        s.detected, s.critical_frequency, s.critical_damping, s.critical_amplitude, s.updates = (
            detected,
            f,
            zeta,
            0.004,
            k,
        )
        s.step(time, 1 / 60)

    for i in range(5):
        update(1.0 + 0.1 * i)
    assert s.adapted and s.pendulum_length_estimate > 0 and s.adaptations == 1
    s.pendulum_lock = 1.0
    s.step(2.0, 1 / 60)  # between ESPRIT's updates: the catch is acted on at once
    assert not s.adapted and s.pendulum_length_estimate == 0.0 and s.adaptations == 2
    for i in range(10):  # held: the detections of the window before the catch change nothing
        update(2.1 + 0.1 * i)
    assert s.pendulum_length_estimate == 0.0 and s.adaptations == 2
    s.pendulum_lock = 0.0
    for i in range(4):
        update(3.2 + 0.1 * i)
    assert not s.adapted
    update(3.6)  # let go: identified through the rigid design's table, without a hold-off, as the first drop
    assert s.adapted and s.adaptations == 3 and s.identified_frequency == pytest.approx(2.12)


def test_a_caught_pendulum_brings_back_the_rigid_design_in_a_system(project_fmus):
    """systems/paper_a/adaptive_relock.ssd: 2.0 Hz dropped at 2.2 s, caught at 9 s, let go at 12 s."""
    r = run_system(
        SYSTEMS / "adaptive_relock.ssd",
        seed=0,
        outputs=["controller.active_design_length", "supervisor.pendulum_length_estimate"],
    )
    t, design = r.time, r["controller.active_design_length"]
    changes = t[np.nonzero(np.diff(design) != 0)[0] + 1]
    assert len(changes) == 3 and changes[0] < 5.0
    assert changes[1] == pytest.approx(9.0, abs=2 / 60)  # the rigid design within a sample of the catch
    assert np.all(design[(t > 9.05) & (t < 12.0)] == 0.0)
    assert 12.0 < changes[2] < 15.0  # identified again after the let-go
    hz = math.sqrt(9.81 / r["supervisor.pendulum_length_estimate"][-1]) / (2 * math.pi)
    assert hz == pytest.approx(2.0, rel=0.05)


def test_a_report_over_some_pendulums_takes_those_between_and_the_off_model_ones_among_them():
    from flexfmu.reports.paper_a_adaptive import Pendulums

    p = Pendulums.chosen([2.5, 1.5, 2.0])
    assert p.frequencies == (1.5, 2.0, 2.5) and p.between == (1.625, 1.875, 2.125, 2.375)
    assert p.off_model == (1.5, 2.0, 2.5) and p.example == 2.0
    one = Pendulums.chosen([1.75])  # no pendulum between, the off-model plants at the one chosen
    assert one.between == () and one.off_model == (1.75,) and one.example == 1.75
    assert one.all_of_them() == "the one pendulum of the tables below"
    with pytest.raises(ValueError, match="pendulum frequencies 2.1: give some of 1.5, 1.75, 2, 2.25, 2.5 Hz"):
        Pendulums.chosen([2.0, 2.1])


@pytest.mark.parametrize("given", ["2.1", "two"])
def test_report_refuses_a_pendulum_it_has_no_design_for(tmp_path, capsys, given):
    from flexfmu.cli import main

    assert main(["report", "paper-a-adaptive", "--out", str(tmp_path / "r"), "--frequencies", given]) == 2
    err = capsys.readouterr().err
    assert f"error: --frequencies {given}:" in err and "Traceback" not in err
    assert not (tmp_path / "r" / "report.md").exists()
