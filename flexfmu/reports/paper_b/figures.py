"""Figs 3, 7 and 8-10: a run's signals, the cut-off sweep, the estimates."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ...physics.gravity_link import SAMPLE_TIME, STIFFNESS
from ...plot import pyplot, save_figure
from .cases import BANDS, CUTOFFS, EXPERIMENTS, HORIZON, IDENTIFIERS, MASSES, SYSTEMS
from .summary import _select, _stats


def figs8_10_estimates(results: list[dict], out: Path) -> list[str]:
    plt = pyplot()

    names = []
    titles = {
        "algebraic": "algebraic identifier",
        "least_squares": "least squares",
        "filtered_least_squares": "least squares, 10 Hz prefilter",
    }
    for fig_no, e in zip((8, 9, 10), EXPERIMENTS):
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 8))
        for ax, ident in zip(axes, IDENTIFIERS):
            for m in MASSES:
                runs = [
                    r
                    for r in _select(
                        results,
                        experiment=e,
                        mass=m,
                        noise="default",
                        encoder="4096",
                        cutoff=10.0,
                        from_hit=e == 3,
                        span=20,
                    )
                    if r["case"]["seed"] == 0
                ]
                if not runs:
                    continue
                data = np.load(runs[0]["case"]["store"])
                (line,) = ax.plot(
                    data["time"], data[f"signal:{ident}.mass_estimate"], linewidth=1, label=f"estimate, {m:.2f} kg"
                )
                ax.axhline(m, color=line.get_color(), linestyle="--", linewidth=0.8)
            ax.set_ylim(-0.5, 4.5)
            ax.set_ylabel("tip mass (kg)")
            ax.set_title(titles[ident], fontsize=9)
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=7, loc="lower right")
        axes[-1].set_xlabel("time (s)")
        fig.suptitle(
            f"Fig. {fig_no}: experiment type {e}"
            + (" (identified from the hit at 0.2 s)" if e == 3 else "")
            + ", default noise, encoder 4096 counts/rev"
        )
        names.append(save_figure(fig, out, f"fig{fig_no}_experiment{e}.png"))
    return names


def fig3_signals(out: Path, seed: int = 0) -> str:
    """Fig. 3 from a co-simulated type-1 run (m2, default sensors): θt estimate (eq. 3), its first and
    second numerical derivatives at Ts (the paper's "important discontinuities" from the encoder),
    beside the central differences over ±20 samples that our least squares uses, and Γ."""
    from ...api import run_system

    plt = pyplot()
    r = run_system(
        SYSTEMS / "experiment1.ssd",
        stop_time=HORIZON,
        seed=seed,
        parameters={"arm.tip_mass": 1.690},
        outputs=["encoder.measured_angle", "strain_gauge.measured_value"],
    )
    t, gamma = r.time, r["strain_gauge.measured_value"]
    ts, c, n = SAMPLE_TIME, STIFFNESS, 20
    theta = r["encoder.measured_angle"] - gamma / c
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 9))
    axes[0].plot(t, np.degrees(theta), linewidth=1)
    axes[0].set_ylabel("θt estimate (deg)")
    axes[1].plot(t[1:], np.diff(theta) / ts, linewidth=0.6, label="difference over one sample")
    axes[1].plot(t[n:-n], (theta[2 * n :] - theta[: -2 * n]) / (2 * n * ts), linewidth=1.2, label="over ±20 samples")
    axes[1].set_ylabel("dθt/dt (rad/s)")
    axes[2].plot(t[1:-1], np.diff(theta, 2) / ts**2, linewidth=0.6, label="difference over one sample")
    axes[2].plot(
        t[n:-n],
        (theta[2 * n :] - 2 * theta[n:-n] + theta[: -2 * n]) / (n * ts) ** 2,
        linewidth=1.2,
        label="over ±20 samples",
    )
    axes[2].set_ylabel("d²θt/dt² (rad/s²)")
    axes[3].plot(t, gamma, linewidth=0.8)
    axes[3].set_ylabel("Γ (N.m)")
    axes[3].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=7)
    axes[2].legend(fontsize=7)
    fig.suptitle(
        "Fig. 3: signals of the identification, experiment type 1, 1.69 kg, 4096 counts/rev, strain gauge 0.05 N.m",
        fontsize=9,
    )
    return save_figure(fig, out, "fig3_signals.png")


def fig7_cutoff(sweep: dict[float, list[dict[str, float]]], reference: dict[str, Any], out: Path) -> str:
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(7, 4))
    cut = sorted(sweep)
    for i, b in enumerate(BANDS):
        y = [min(sweep[c][i]["median"], HORIZON + 0.5) for c in cut]
        ax.plot(cut, y, marker="o", label=f"filtered LS, {int(100 * b)} %")
    for k, (name, stats) in enumerate(reference.items()):
        ax.axhline(
            min(stats[0]["median"], HORIZON + 0.5),
            color=f"C{len(BANDS) + k}",
            linestyle="--",
            linewidth=1,
            label=f"{name}, 10 %",
        )
    ax.axhline(HORIZON, color="grey", linewidth=0.6)
    ax.text(cut[0], HORIZON + 0.05, "> 5 s (not reached)", fontsize=7, color="grey")
    ax.set_xlabel("prefilter cut-off (Hz)")
    ax.set_ylabel("convergence time (s)")
    ax.set_title("Fig. 7: convergence time against cut-off, 2.93 kg, experiment type 1")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return save_figure(fig, out, "fig7_cutoff.png")


def fig7_cutoff_sweep(results: list[dict]) -> dict[float, list[dict[str, float]]]:
    """Fig. 7's data: the filtered least squares' convergence times (each band) against the cut-off,
    experiment type 1 with m3, default noise."""
    return {
        c: [
            _stats(
                [
                    r["times"]["filtered_least_squares"][i]
                    for r in _select(
                        results, experiment=1, mass=2.930, noise="default", encoder="4096", cutoff=c, span=20
                    )
                ]
            )
            for i in range(len(BANDS))
        ]
        for c in CUTOFFS
    }
