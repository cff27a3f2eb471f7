"""Figs 15-18: a drop, its singular values, the disturbance test, the drop during the slew."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ...control.roots import length_of
from ...plot import pyplot, save_figure
from .cases import EXAMPLE_HZ, RELEASE, SYSTEMS, hz_of


def _example_drop(drops: Any, hz: float) -> Any:
    """The recorded signals of the drop the figures show: `hz`, seed 0."""
    pick = next(
        r for r in drops.rows if r["seed"] == 0 and abs(r["parameters"]["arm.pendulum_length"] - length_of(hz)) < 1e-12
    )
    return np.load(drops.out / "runs" / f"{pick['run']}.npz")


def fig16_drop(out: Path, drops: Any, hz: float = EXAMPLE_HZ) -> str:
    """Fig. 16: one drop (`hz`, seed 0) under the self-tuning regulator."""
    plt = pyplot()
    d = _example_drop(drops, hz)
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 8))
    axes[0].plot(d["time"], np.degrees(d["signal:arm.pendulum_angle"]))
    axes[0].axhspan(-5, 5, color="grey", alpha=0.2)
    axes[0].set_ylabel("pendulum (deg)")
    axes[1].plot(d["time"], 1000 * d["signal:arm.payload_position"])
    axes[1].set_ylabel("payload (mm)")
    fresh = np.where(d["signal:esprit.detected"] > 0, d["signal:esprit.critical_frequency"], np.nan)
    axes[2].step(d["time"], fresh, where="post", label="critical pole (Hz), while detected")
    axes[2].step(d["time"], d["signal:esprit.detected"], where="post", label="detected")
    axes[2].step(d["time"], d["signal:supervisor.adapted"], where="post", label="adapted")
    axes[2].legend(fontsize=8)
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.axvline(RELEASE, color="k", linewidth=0.6)
        ax.grid(alpha=0.3)
    fig.suptitle(f"Fig. 16: pendulum drop ({hz:g} Hz) under the self-tuning regulator")
    return save_figure(fig, out, "fig16_drop.png")


def fig15_singular_values(out: Path, drops: Any, hz: float = EXAMPLE_HZ) -> str:
    """Fig. 15: the singular values of that drop at its first detection, and before the release."""
    plt = pyplot()
    d = _example_drop(drops, hz)
    fig, ax = plt.subplots(figsize=(6, 4))
    k = int(np.argmax(d["signal:esprit.detected"] > 0))
    sv = [d[f"signal:esprit.singular_value_{i}"][k] for i in range(1, 7)]
    before = [d[f"signal:esprit.singular_value_{i}"][int(np.argmin(np.abs(d["time"] - 2.0)))] for i in range(1, 7)]
    ax.semilogy(range(1, 7), sv, "o-", label=f"first detection, t = {d['time'][k]:.1f} s")
    ax.semilogy(range(1, 7), before, "x--", label="before the release, t = 2.0 s")
    ax.set_xlabel("singular value number")
    ax.set_ylabel("singular value of Y U-perp")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_title("Fig. 15: singular values")
    return save_figure(fig, out, "fig15_singular_values.png")


def fig17_disturbance(out: Path, dist: Any) -> str:
    """Fig. 17: the disturbance test (seed 0): impulses and a release hanging still."""
    plt = pyplot()
    drow = next(r for r in dist.rows if r["seed"] == 0)
    d = np.load(dist.out / "runs" / f"{drow['run']}.npz")
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    axes[0].plot(d["time"], np.degrees(d["signal:arm.pendulum_angle"]))
    axes[0].set_ylabel("pendulum (deg)")
    axes[1].plot(d["time"], 1000 * d["signal:arm.payload_position"], label="payload (mm)")
    axes[1].step(d["time"], 10 * d["signal:supervisor.adapted"], where="post", label="adapted (x10)")
    axes[1].legend(fontsize=8)
    axes[1].set_xlabel("time (s)")
    for ax in axes:
        for t in (1.0, 4.0, 7.0):
            ax.axvline(t, color="k", linewidth=0.6)
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 17: impulse (locked), release hanging still (4 s), impulse (7 s)")
    return save_figure(fig, out, "fig17_disturbance.png")


def fig18_drop_and_slew(out: Path) -> tuple[str, dict[str, float]]:
    """Fig. 18: the pendulum let go at 1 s as a 60 cm slew begins (systems/paper_a/adaptive_drop_slew.ssd,
    seed 0), and what it measures: the hub's sweep, the adaptation, the payload at the end."""
    from ...api import run_system

    plt = pyplot()
    r = run_system(
        SYSTEMS / "adaptive_drop_slew.ssd",
        seed=0,
        outputs=[
            "arm.pendulum_angle",
            "arm.payload_position",
            "arm.hub_angle",
            "supervisor.adapted",
            "supervisor.pendulum_length_estimate",
            "scenario.signal_1",
        ],
    )
    t, adapted = r.time, r["supervisor.adapted"] > 0
    hub = np.degrees(r["arm.hub_angle"])
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 8))
    axes[0].plot(t, np.degrees(r["arm.pendulum_angle"]))
    axes[0].axhspan(-5, 5, color="grey", alpha=0.2)
    axes[0].set_ylabel("pendulum (deg)")
    axes[1].plot(t, 100 * r["arm.payload_position"], label="payload (cm)")
    axes[1].plot(t, 100 * r["scenario.signal_1"], "--", label="commanded (cm)")
    axes[1].legend(fontsize=8)
    axes[2].plot(t, hub, label="hub angle (deg)")
    axes[2].step(t, 10 * adapted, where="post", label="adapted (x10)")
    axes[2].legend(fontsize=8)
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.axvline(1.0, color="k", linewidth=0.6)
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 18: drop and slew (pendulum let go at 1 s as the 60 cm slew begins)")
    name = save_figure(fig, out, "fig18_drop_and_slew.png")
    t_adapt = float(t[np.argmax(adapted)]) if adapted.any() else math.inf
    return name, {
        "hub_sweep_deg": float(np.max(hub) - np.min(hub)),
        "slew_cm": float(100 * np.ptp(r["scenario.signal_1"])),
        "adaptation_time": t_adapt,
        "identified_hz": hz_of(float(r["supervisor.pendulum_length_estimate"][-1])),
        "pendulum_within_5_deg_s": float(t[np.abs(np.degrees(r["arm.pendulum_angle"])) > 5][-1]),
        "payload_error_end_mm": float(1000 * abs(r["arm.payload_position"][-1] - r["scenario.signal_1"][-1])),
    }
