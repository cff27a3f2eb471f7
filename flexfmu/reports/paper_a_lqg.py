"""`flexfmu report paper-a-lqg`: paper A's Figs 8 to 10 and the mismatch result, from the models'
linear algebra and from co-simulation of the FMUs (systems/paper_a)."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from .. import project
from ..control.lqg import Weights, closed_loop, delay_range, design, open_loop_pendulum_hz, pendulum_root, step_metrics
from ..control.roots import length_of as length
from ..plot import pyplot, save_figure

SYSTEMS = project.SYSTEMS / "paper_a"
LOCUS_HZ = tuple(round(2.5 - 0.05 * i, 2) for i in range(31))  # 2.5 .. 1.0 Hz, then beyond for the margin
EXTRA_HZ = (0.9, 0.8, 0.7, 0.65, 0.6, 0.55, 0.5)
FAST = Weights(payload_position=0.03)
SENSOR_NOISE = np.array(
    [0.001, 0.005, 0.002]
)  # vision position (m), orientation (rad), hub rate (rad/s): systems/paper_a/*.ssv
# the dynamic designs as first tuned: a soft position loop, the hub rate weighed at its noise, no prefilter
FIRST_TUNING = Weights(
    dynamic_payload_position=0.15,
    pendulum_rate=0.4,
    bob_force_noise=0.02,
    short_bob_force_noise=0.02,
    dynamic_rate_noise=0.002,
    dynamic_orientation_noise=0.005,
    reference_filter_hz=0.0,
)
# the first tuning and neighbours of ours
TRADE_OFF = {
    "before": FIRST_TUNING,
    "ours": Weights(),
    "ours unscheduled (0.015 N at every length)": Weights(short_bob_force_noise=0.015),
    "softer position (0.05 m)": Weights(dynamic_payload_position=0.05),
    "more pendulum weight (0.4 rad/s)": Weights(pendulum_rate=0.4),
    "less bob noise (0.01 N up to 2.0 Hz)": Weights(bob_force_noise=0.01),
    "more bob noise (0.02 N up to 2.0 Hz)": Weights(bob_force_noise=0.02),
    "less torque noise (0.015 N.m)": Weights(torque_noise=0.015),
    "still less torque noise (0.005 N.m)": Weights(torque_noise=0.005),
}
TRADE_OFF_HZ = (1.5, 1.75, 2.0, 2.25, 2.5)
# arms off the design model (the fitted arm that the designs, eq. 13 and the swing correction use), as
# ArmProperties factors; report paper-a-adaptive runs the adaptive systems on them (PendulumArm's *_factor)
OFF_MODEL_ARMS = {
    "hub inertia +5 %": {"hub_inertia": 1.05},
    "beam EI -5 %": {"bending_stiffness": 0.95},
    "pad mass +5 %": {"pad_mass": 1.05},
    "all three": {"hub_inertia": 1.05, "bending_stiffness": 0.95, "pad_mass": 1.05},
}
# the estimator with the 30 ms delay in its model (ours) or without it, as the paper's, at its 5 Hz shaping and lower
DELAY_OPTIONS = {
    "ours: delay in the estimator": Weights(),
    "paper's: delay unmodelled, shaping 5 Hz": Weights(model_vision_delay=False),
    "delay unmodelled, shaping 3 Hz": Weights(model_vision_delay=False, shaping_corner_hz=3.0),
    "delay unmodelled, shaping 2 Hz": Weights(model_vision_delay=False, shaping_corner_hz=2.0),
    "first tuning, delay unmodelled": replace(FIRST_TUNING, model_vision_delay=False),
}
DELAY_HZ = (None, 1.5, 2.0, 2.5)  # None: the rigid design on the locked plant


def _zeta(s: complex) -> float:
    return float(-s.real / abs(s))


def locus(weights: Weights, frequencies: tuple[float, ...]) -> list[dict[str, float]]:
    d = design(None, weights)
    rows = []
    for hz in frequencies:
        cl = closed_loop(d, length(hz))
        root = pendulum_root(cl, length(hz))
        rows.append(
            {
                "pendulum_hz": hz,
                "coupled_hz": open_loop_pendulum_hz(length(hz)),
                "root_real": root.real,
                "root_imag": root.imag,
                "root_hz": root.imag / (2 * math.pi),
                "damping": _zeta(root),
                "stable": bool(np.max(cl.poles().real) < 0),
            }
        )
    return rows


def mismatch(design_hz: float, factors: np.ndarray, weights: Weights = Weights()) -> list[dict[str, float]]:
    d = design(length(design_hz), weights)
    rows = []
    for f in factors:
        plant = length(design_hz * f)
        cl = closed_loop(d, plant)
        rows.append(
            {
                "plant_over_design": float(f),
                "stable": bool(np.max(cl.poles().real) < 0),
                "max_real": float(np.max(cl.poles().real)),
                "pendulum_damping": _zeta(pendulum_root(cl, plant)),
            }
        )
    return rows


def _run(name: str, **parameters: Any):
    from ..api import run_system

    return run_system(SYSTEMS / f"{name}.ssd", parameters=parameters or None)


def _open_loop_release(out: Path) -> tuple[float, Any]:
    """The pendulum released from 45 deg with no control: time to stay within 5 deg."""
    from ..api import run_system
    from ..packaging.builder import DEFAULT_OUT
    from ..ssp import ssd_writer

    path = ssd_writer.write(
        out / "open_loop_release.ssd",
        [
            ssd_writer.component(
                "arm", DEFAULT_OUT / "PendulumArm.fmu", "1/60", pendulum_locked=False, pendulum_length=length(2.0)
            )
        ],
        stop=90.0,
        name="open_loop_release",
    )
    r = run_system(path, outputs=["arm.pendulum_angle"])
    phi = np.degrees(np.abs(r["arm.pendulum_angle"]))
    return float(r.time[phi > 5][-1]) if np.any(phi > 5) else 0.0, r


def fig8_step_responses(out: Path) -> dict[str, dict[str, float]]:
    """Fig. 8: the 10 cm step of the payload position, rigid and dynamic design (co-simulated)."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    data = {}
    for name, label, style in (
        ("step_rigid", "rigid payload, rigid design", "-"),
        ("step_dynamic", "free pendulum (2.0 Hz), dynamic design", "--"),
    ):
        r = _run(name)
        after = r.time >= 1.0
        m = step_metrics(r.time[after] - 1.0, r["arm.payload_position"][after], 0.1)
        m["final_error_mm"] = 1000 * abs(r.at("arm.payload_position", r.time[-1]) - 0.1)
        m["peak_torque"] = float(np.max(np.abs(r["controller.hub_torque"])))
        data[name] = m
        axes[0].plot(r.time, 100 * r["arm.payload_position"], style, label=label)
        axes[1].step(r.time, r["controller.hub_torque"], style, where="post", label=label)
    axes[0].set_ylabel("payload position (cm)")
    axes[1].set_ylabel("hub torque (N.m)")
    axes[1].set_xlabel("time (s)")
    axes[0].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 8: 10 cm step of the payload position (co-simulation, 30 ms vision delay)")
    save_figure(fig, out, "fig8_step.png")
    return data


def fig9_pendulum_release(out: Path) -> dict[str, float]:
    """Fig. 9: the 2.0 Hz pendulum released from 45 deg, closed loop and open loop (co-simulated)."""
    plt = pyplot()
    r = _run("pendulum_release")
    phi = np.degrees(np.abs(r["arm.pendulum_angle"]))
    after = r.time > 1.0
    settle = float(r.time[after][phi[after] > 5][-1] - 1.0) if np.any(phi[after] > 5) else 0.0
    cl = closed_loop(design(length(2.0)), length(2.0))
    root = pendulum_root(cl, length(2.0))
    open_settle, open_run = _open_loop_release(out)
    data = {
        "within_5_deg_after_release_s": settle,
        "closed_loop_pendulum_damping": _zeta(root),
        "closed_loop_pendulum_hz": root.imag / (2 * math.pi),
        "open_loop_within_5_deg_s": open_settle,
        "payload_peak_mm": float(1000 * np.max(np.abs(r["arm.payload_position"]))),
    }
    fig, axes = plt.subplots(2, 1, figsize=(8, 6))
    axes[0].plot(r.time, np.degrees(r["arm.pendulum_angle"]), label="dynamic design")
    axes[0].axhspan(-5, 5, color="grey", alpha=0.2)
    axes[0].set_ylabel("pendulum angle (deg)")
    axes[0].set_title(
        f"closed loop: within 5 deg {settle:.2f} s after the release; pendulum root damping {100 * _zeta(root):.1f} %",
        fontsize=9,
    )
    axes[1].plot(open_run.time, np.degrees(open_run["arm.pendulum_angle"]), color="tab:red")
    axes[1].axhspan(-5, 5, color="grey", alpha=0.2)
    axes[1].set_ylabel("pendulum angle (deg)")
    axes[1].set_xlabel("time (s)")
    axes[1].set_title(f"open loop: within 5 deg after {open_settle:.0f} s", fontsize=9)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 9: pendulum (2.0 Hz) released from 45 deg")
    save_figure(fig, out, "fig9_release.png")
    return data


def fig10_rigid_design_locus(out: Path) -> dict[str, list[dict[str, float]]]:
    """Fig. 10: the roots of the rigid designs (default and fast) against the pendulum frequency."""
    plt = pyplot()
    data = {"default": locus(Weights(), LOCUS_HZ + EXTRA_HZ), "fast": locus(FAST, LOCUS_HZ + EXTRA_HZ)}
    fig, ax = plt.subplots(figsize=(7, 6))
    for key, label, marker in (("default", "rigid design (rise 2 s)", "o"), ("fast", "faster rigid design", "s")):
        rows = [x for x in data[key] if x["pendulum_hz"] >= 1.0]
        ax.plot(
            [x["root_real"] for x in rows],
            [x["root_imag"] / (2 * math.pi) for x in rows],
            marker + "-",
            markersize=3,
            label=f"{label}: pendulum root, 2.5 -> 1.0 Hz",
        )
        for d in (design(None, Weights() if key == "default" else FAST),):
            p = closed_loop(d, None).poles()
            p = p[(p.imag > 0) & (p.imag < 2 * math.pi * 4)]
            ax.plot(p.real, p.imag / (2 * math.pi), "x", markersize=8, label=f"{label}: rigid payload roots")
    ax.axvline(0, color="k", linewidth=0.8)
    ax.set_xlabel("real part (1/s)")
    ax.set_ylabel("frequency (Hz)")
    ax.set_xlim(-1.5, 0.3)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    ax.set_title("Fig. 10: closed-loop roots of the rigid designs with a free pendulum")
    save_figure(fig, out, "fig10_locus.png")
    return data


def divergence(fast_locus: list[dict[str, float]]) -> dict[str, float]:
    """The fast rigid design with a 0.9 Hz pendulum, co-simulated: measured against predicted growth."""
    r = _run("rigid_controller_free_pendulum")
    t, phi = r.time, r["arm.pendulum_angle"]
    early, late = np.abs(phi[(t > 2) & (t < 7)]).max(), np.abs(phi[(t > 25) & (t < 30)]).max()
    return {
        "pendulum_hz": 0.9,
        "amplitude_2_7_s_deg": math.degrees(early),
        "amplitude_25_30_s_deg": math.degrees(late),
        "measured_growth_rate": math.log(late / early) / 23,
        "predicted_growth_rate": next(x["root_real"] for x in fast_locus if x["pendulum_hz"] == 0.9),
    }


def mismatch_table(weights: Weights = Weights()) -> dict[str, list[dict[str, float]]]:
    """Dynamic designs for 1.5, 2.0 and 2.5 Hz on plants whose pendulum frequency is 0.5 to 1.5 times."""
    factors = np.round(np.arange(0.5, 1.51, 0.05), 2)
    return {str(hz): mismatch(hz, factors, weights) for hz in (1.5, 2.0, 2.5)}


def noise_trade_off() -> dict[str, dict[str, Any]]:
    """Per candidate weights: payload RMS from the sensor noise (worst over TRADE_OFF_HZ, and per sensor
    there), the least pendulum-root damping, and the step's rise time, each design on its own plant; and
    the slowest closed-loop pole of each design on its pendulum with the arms off the design model
    (OFF_MODEL_ARMS), worst over the designs."""
    from ..physics.flexible_arm import scaled_arm  # scipy.linalg: not for paper-a-adaptive's sweep workers

    rows = {}
    for name, w in TRADE_OFF.items():
        per_hz, off = [], []
        for hz in TRADE_OFF_HZ:
            d = design(length(hz), w)
            cl = closed_loop(d, length(hz))
            rms = cl.payload_noise_rms(d, SENSOR_NOISE)
            per_hz.append(
                {
                    "hz": hz,
                    "rms_mm": float(1000 * np.linalg.norm(rms)),
                    "by_sensor_mm": (1000 * rms).tolist(),
                    "damping": _zeta(pendulum_root(cl, length(hz))),
                    "pendulum_rms_deg": math.degrees(float(np.linalg.norm(cl.pendulum_noise_rms(d, SENSOR_NOISE)))),
                }
            )
            for arm, factors in OFF_MODEL_ARMS.items():
                poles = closed_loop(d, length(hz), arm=scaled_arm(factors)).poles()
                off.append({"hz": hz, "arm": arm, "max_real": float(np.max(poles.real))})
        y, _ = closed_loop(design(length(2.0), w), length(2.0)).step(0.1, 600)
        worst = max(per_hz, key=lambda x: float(x["rms_mm"]))
        slowest = max(off, key=lambda x: float(x["max_real"]))  # type: ignore[arg-type]
        rows[name] = {
            "per_hz": per_hz,
            "worst_rms_mm": worst["rms_mm"],
            "worst_hz": worst["hz"],
            "worst_by_sensor_mm": worst["by_sensor_mm"],
            "least_damping": min(x["damping"] for x in per_hz),
            "rise_time": step_metrics(np.arange(600) / 60, y, 0.1)["rise_time"],
            "off_model": off,
            "off_model_max_real": slowest["max_real"],
            "off_model_worst": f"{slowest['arm']}, {slowest['hz']} Hz",
        }
    return rows


def delay_table() -> dict[str, list[dict[str, Any]]]:
    """Per estimator option and design: the slowest closed-loop pole at the 30 ms delay and the range of
    vision delays (samples of 1/60 s) the design holds stable through it."""
    out = {}
    for name, w in DELAY_OPTIONS.items():
        rows = []
        for hz in DELAY_HZ:
            plant = None if hz is None else length(hz)
            d = design(plant, w)
            rows.append(
                {
                    "design_hz": hz,
                    "max_real": float(np.max(closed_loop(d, plant).poles().real)),
                    "delay_range_samples": delay_range(d, plant),
                }
            )
        out[name] = rows
    return out


def _stable_range(rows: list[dict]) -> str:
    """The plant/design frequencies, without a break through 1.0, over which the loop is stable."""
    rows = sorted(rows, key=lambda x: x["plant_over_design"])
    at = next(i for i, x in enumerate(rows) if abs(x["plant_over_design"] - 1.0) < 1e-9)
    if not rows[at]["stable"]:
        return "unstable at 1.00"
    lo = hi = at
    while lo > 0 and rows[lo - 1]["stable"]:
        lo -= 1
    while hi + 1 < len(rows) and rows[hi + 1]["stable"]:
        hi += 1
    return f"{rows[lo]['plant_over_design']:.2f} .. {rows[hi]['plant_over_design']:.2f}"


def _first_unstable(rows: list[dict]) -> str:
    bad = [x["pendulum_hz"] for x in rows if not x["stable"]]
    return f"{max(bad):.2f} Hz" if bad else "none down to 0.5 Hz"


def _delay_cell(x: dict) -> str:
    rng = x["delay_range_samples"]
    span = "unstable" if rng is None else f"{rng[0]}-{rng[1]}" + ("+" if rng[1] >= 12 else "") + " samples"
    return f"{x['max_real']:+.3f} 1/s, {span}"


def _steps(data: dict[str, Any]) -> list[str]:
    """The opening and Fig. 8: the payload's step."""
    md = [
        "# Paper A rebuilt: frequency-shaped LQG end-point control",
        "",
        "Co-simulation of systems/paper_a (PendulumArm, vision sensors at 60 Hz with 30 ms delay, hub rate sensor, "
        "LqgController at 60 Hz) and the linear algebra of the same models (flexfmu/control/lqg.py).",
        "",
        "## Fig. 8: step of the payload position",
        "",
        "| case | overshoot | rise time 10-90 % | final error | peak torque |",
        "|---|---|---|---|---|",
    ]
    for name, m in data["step"].items():
        md.append(
            f"| {name} | {m['overshoot_percent']:.1f} % | {m['rise_time']:.2f} s | {m['final_error_mm']:.2f} mm | "
            f"{m['peak_torque']:.3f} N.m |"
        )
    return md


def _release_and_locus(data: dict[str, Any]) -> list[str]:
    """Figs 9 and 10: the pendulum released, the rigid design with a free pendulum, the loci."""
    md: list[str] = []
    md += [
        "",
        "Paper: negligible overshoot, a two-second rise time, robust to the 30 ms delay.",
        "",
        "![fig8](fig8_step.png)",
        "",
        "## Fig. 9: pendulum released from 45 deg",
        "",
        f"- closed loop (dynamic design): within 5 deg {data['release']['within_5_deg_after_release_s']:.2f} s after "
        f"the release; pendulum root damping {100 * data['release']['closed_loop_pendulum_damping']:.1f} % at "
        f"{data['release']['closed_loop_pendulum_hz']:.2f} Hz; payload within "
        f"{data['release']['payload_peak_mm']:.1f} mm",
        f"- open loop: within 5 deg after {data['release']['open_loop_within_5_deg_s']:.0f} s",
        "- paper: damping 5 % (from below 0.5 %), damped in about 3 s against about a minute open loop",
        "",
        "![fig9](fig9_release.png)",
        "",
        "## Fig. 10: the rigid design with a free pendulum",
        "",
        "| pendulum sqrt(g/l) | coupled open loop | default: pendulum root | damping | stable | "
        "fast: pendulum root | damping | stable |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for a, b in zip(data["locus"]["default"], data["locus"]["fast"]):
        if a["pendulum_hz"] in (2.5, 2.0, 1.5, 1.25, 1.1, 1.0, 0.9, 0.8, 0.7, 0.6):
            md.append(
                f"| {a['pendulum_hz']:.2f} Hz | {a['coupled_hz']:.2f} Hz | {a['root_hz']:.2f} Hz | "
                f"{100 * a['damping']:.2f} % | {'yes' if a['stable'] else 'no'} | {b['root_hz']:.2f} Hz | "
                f"{100 * b['damping']:.2f} % | {'yes' if b['stable'] else 'no'} |"
            )
    return md


def _mismatch(data: dict[str, Any]) -> list[str]:
    """A dynamic design on a pendulum of another frequency."""
    md: list[str] = []
    md += [
        "",
        "(Below about 0.8 Hz the pendulum root meets the rigid-body roots and the pole picked as the "
        "pendulum's can be another; the stable column is the whole closed loop.)",
        "",
        f"The rigid design whose step rises in 2 s (position weight 0.15 m) leaves the pendulum root lightly "
        f"damped over 2.5 to 1.0 Hz, as the paper found, but stays stable down to a first unstable pendulum "
        f"frequency of {_first_unstable(data['locus']['default'])}: its closed-loop rigid-body roots sit near "
        "0.5-0.75 Hz, and the pendulum root turns unstable only when its frequency comes down to them. The faster "
        "variant (position weight 0.03 m, rise 0.6 s) has its rigid roots higher and goes unstable at "
        f"{_first_unstable(data['locus']['fast'])}, near 1 Hz as in the paper. Co-simulation of the faster design "
        f"with a 0.9 Hz pendulum (systems/paper_a/rigid_controller_free_pendulum.ssd) diverges: amplitude "
        f"{data['divergence']['amplitude_2_7_s_deg']:.1f} deg at 2-7 s, "
        f"{data['divergence']['amplitude_25_30_s_deg']:.1f} deg at 25-30 s, growth rate "
        f"{data['divergence']['measured_growth_rate']:.3f} 1/s against {data['divergence']['predicted_growth_rate']:.3f} "
        "1/s predicted.",
        "",
        "![fig10](fig10_locus.png)",
        "",
        "## Mismatch: a dynamic design on a pendulum of another frequency",
        "",
        "| design | stable for plant/design frequency | damping at 0.9 | at 1.1 | delay unmodelled (the paper's "
        "option): stable for |",
        "|---|---|---|---|---|",
    ]
    for hz, rows in data["mismatch"].items():
        at = {x["plant_over_design"]: x for x in rows}
        md.append(
            f"| {hz} Hz | {_stable_range(rows)} | {100 * at[0.9]['pendulum_damping']:.1f} % | "
            f"{100 * at[1.1]['pendulum_damping']:.1f} % | {_stable_range(data['mismatch_paper_option'][hz])} |"
        )
    md += [
        "",
        "Paper: a dynamic design whose pendulum frequency is 10 % off goes unstable. Ours, with the delay in "
        "the estimator, are more robust: the Kalman filter is disturbed at the bob, so it keeps tracking a "
        "pendulum that is off its model; the stable range above is the measured margin (the damping at 1.1 "
        "shows how little is left at 2.5 Hz). With the delay left out of the estimator, as the paper's, every "
        "dynamic design goes unstable on a pendulum 10 % higher in frequency than its own, as the paper found.",
        "",
    ]
    return md


def _noise(data: dict[str, Any]) -> list[str]:
    """The sensor noise on the payload: the dynamic designs' trade-off."""
    md: list[str] = []
    md += [
        "## The sensor noise on the payload: the dynamic designs' trade-off",
        "",
        "Steady-state RMS payload position from the sensor noise of systems/paper_a (1 mm and 5 mrad of vision "
        "noise, 2 mrad/s on the hub rate), by a discrete Lyapunov equation of the closed loop, each design on its "
        f"own plant, over {', '.join(map(str, TRADE_OFF_HZ))} Hz; the least pendulum-root damping over the same; "
        "the 2.0 Hz design's step rise time; and the slowest closed-loop pole of the same designs on their "
        "pendulums when the arm is off the design model as in `report paper-a-adaptive` (hub inertia +5 %, "
        "beam EI -5 %, pad mass +5 %, all three), worst over designs and arms.",
        "",
        "| weights | worst RMS | at | position / orientation / hub rate there | least pendulum damping "
        "| 2.5 Hz: RMS, damping, pendulum RMS | rise time | arm off the model: slowest pole |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, row in data["noise_trade_off"].items():
        short = row["per_hz"][-1]
        md.append(
            f"| {name} | {row['worst_rms_mm']:.2f} mm | {row['worst_hz']} Hz | "
            + " / ".join(f"{x:.2f}" for x in row["worst_by_sensor_mm"])
            + f" mm | {100 * row['least_damping']:.1f} % | {short['rms_mm']:.2f} mm, "
            f"{100 * short['damping']:.1f} %, {short['pendulum_rms_deg']:.2f} deg | {row['rise_time']:.2f} s | "
            f"{row['off_model_max_real']:+.4f} 1/s ({row['off_model_worst']}) |"
        )
    md += [
        "",
        "The noise reaches the payload through the pendulum feedback: the noisy pendulum-rate estimate is "
        "torque noise, which the rigid body integrates into a slow wander. 'before' (a 0.15 m position weight, "
        "the hub rate weighed at its 2 mrad/s) let it grow; ours stiffens the position loop and sees the "
        "reference through a 0.27 Hz prefilter, so that the step still rises in 2 s. More pendulum weight or bob "
        "noise damps the pendulum more and lets more noise through; less, the reverse. The long pendulums set "
        "the worst RMS; the short ones had noise to spare and the least damped pendulum, so ours spends it there: "
        "from 2.0 to 2.5 Hz the bob force noise of the estimator goes from 0.015 to 0.025 N "
        "(Weights.bob_force_noise_for). More regulator weight on the pendulum rate (0.4 rad/s) damps it more "
        "but leaves the pendulum noisier and the payload too (the 'more pendulum weight' row). The dynamic designs' estimators weigh the vision orientation as 20 mrad, four times the "
        "sensor's 5 mrad (Weights.dynamic_orientation_noise), as they weigh the hub rate as five times its: at its "
        "own 5 mrad the orientation carried 0.71 of the 0.89 mm at 1.5 Hz; 'before' keeps the 5 mrad. The "
        "sensor noise also keeps the pendulum itself swinging: at 2.5 Hz by "
        f"{data['noise_trade_off']['ours']['per_hz'][-1]['pendulum_rms_deg']:.2f} deg RMS, nearly all from the vision "
        "position, so that 5 deg is less than four of those.",
        "",
        "Less process noise on the hub torque makes the estimator trust its torque model more: less of the "
        "sensor noise reaches the payload and the pendulum (at 0.005 N.m "
        f"{data['noise_trade_off']['still less torque noise (0.005 N.m)']['worst_rms_mm']:.2f} mm worst and "
        f"{data['noise_trade_off']['still less torque noise (0.005 N.m)']['per_hz'][-1]['pendulum_rms_deg']:.2f} deg "
        "at 2.5 Hz), but the designs then lose the arm that is 5 % off the design model (the last column: "
        f"{data['noise_trade_off']['less torque noise (0.015 N.m)']['off_model_max_real']:+.4f} 1/s at 0.015 N.m, "
        f"{data['noise_trade_off']['still less torque noise (0.005 N.m)']['off_model_max_real']:+.4f} 1/s at "
        "0.005 N.m), on which `report paper-a-adaptive` runs them. Ours keep 0.05 N.m.",
        "",
    ]
    return md


def _delay(data: dict[str, Any]) -> list[str]:
    """The 30 ms delay: in the estimator, or left to the frequency shaping."""
    md: list[str] = []
    md += [
        "## The 30 ms delay: in the estimator, or left to the frequency shaping",
        "",
        "The paper leaves the vision delay out of the estimator's model and relies on the control weighting that "
        "rises above 5 Hz. Ours models it (two samples). Each cell: the slowest closed-loop pole at the 30 ms "
        "delay, and the vision delays (in samples of 1/60 s; 2 is the 30 ms) over which the design stays stable.",
        "",
        "| estimator | " + " | ".join("rigid" if hz is None else f"{hz} Hz" for hz in DELAY_HZ) + " |",
        "|---|" + "---|" * len(DELAY_HZ),
    ]

    for name, rows in data["delays"].items():
        md.append(f"| {name} | " + " | ".join(_delay_cell(x) for x in rows) + " |")
    md += [
        "",
        "With the delay in the model every design holds to at least 3 samples (50 ms). Without it the rigid "
        "design is as robust, as the paper found, and the dynamic designs hold the 30 ms with little to spare "
        "(the 2.5 Hz design not a sample more); a lower shaping corner changes little. The first tuning, which "
        "trusted the vision orientation at its 5 mrad, was unstable without the delay at 2.0 and 2.5 Hz.",
        "",
    ]
    return md


def markdown(data: dict[str, Any]) -> str:
    """report.md from the figures' and tables' data."""

    sections = [_steps(data), _release_and_locus(data), _mismatch(data), _noise(data), _delay(data)]
    return "\n".join(line for section in sections for line in section)


def report(out: Path) -> Path:
    """The paper A LQG report: each figure and table, then report.md and paper_a_lqg.json."""
    from ..packaging.builder import build_fmus

    out.mkdir(parents=True, exist_ok=True)
    build_fmus()
    data: dict[str, Any] = {
        "step": fig8_step_responses(out),
        "release": fig9_pendulum_release(out),
        "locus": fig10_rigid_design_locus(out),
    }
    data["divergence"] = divergence(data["locus"]["fast"])
    data["mismatch"] = mismatch_table()
    data["mismatch_paper_option"] = mismatch_table(Weights(model_vision_delay=False))  # the delay unmodelled
    data["noise_trade_off"] = noise_trade_off()
    data["delays"] = delay_table()
    (out / "report.md").write_text(markdown(data))
    (out / "paper_a_lqg.json").write_text(json.dumps(data, indent=1, default=float))
    return out / "report.md"
