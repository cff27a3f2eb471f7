"""How well each identifier reads a dropped pendulum from the same data, and the bound on it.

Records paper A's drop (systems/paper_a/adaptive_drop.ssd, the rigid design throughout: the
supervisor never adapts) for pendulums from 1.5 to 2.5 Hz over noise seeds and once without sensor
noise, then replays the recorded measurements and hub torque offline through
  - ESPRIT and the Supervisor (EspritIdentifier, Supervisor: the paper's self-tuning regulator), and
  - the FilterBankSupervisor at several decision times,
which is exactly what each sees in closed loop up to its own adaptation. It prints each one's
adaptation time after the release and its frequency error (median, spread, worst), and the
Cramér-Rao bound on the swing's frequency from the noise-free recording: one damped mode in the
three measured channels (vision 1 mm, 5 mrad; hub rate 2 mrad/s), its amplitudes fitted, over the
first seconds after the release. The bound is a floor for any unbiased estimator of that mode.

Run: python benchmarks/pendulum_identification.py [--seeds 6]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from flexfmu import build_fmus, run_system
from flexfmu.control.roots import length_of
from flexfmu.models import EspritIdentifier, FilterBankSupervisor, Supervisor
from flexfmu.reports.paper_a_adaptive.cases import NOISE_FREE as QUIET
from flexfmu.reports.paper_a_adaptive.cases import RELEASE, SENSORS, hz_of
from flexfmu.reports.paper_a_lqg import SENSOR_NOISE as NOISE

SYSTEM = Path(__file__).resolve().parent.parent / "systems" / "paper_a" / "adaptive_drop.ssd"
FREQUENCIES = (1.5, 1.625, 1.75, 1.875, 2.0, 2.125, 2.25, 2.375, 2.5)
MEASURED = [f"{sensor}.measured_value" for sensor in SENSORS]


def record(hz: float, seed: int, quiet: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, measured outputs (samples, 3), hub torque) at the 60 Hz samples of a 6 s drop."""
    params = {"arm.pendulum_length": length_of(hz), "supervisor.persistence": 100000, **(QUIET if quiet else {})}
    r = run_system(SYSTEM, stop_time=6.0, seed=seed, parameters=params, outputs=MEASURED + ["controller.hub_torque"])
    keep = np.abs(r.time * 60 - np.round(r.time * 60)) < 1e-6
    return r.time[keep], np.column_stack([r[name] for name in MEASURED])[keep], r["controller.hub_torque"][keep]


def esprit(t: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(adaptation time after the release, identified sqrt(g/l) Hz) of ESPRIT and the Supervisor."""
    identifier, supervisor = EspritIdentifier(), Supervisor()
    identifier.initialize(0.0)
    supervisor.initialize(0.0)
    for k in range(len(t)):
        identifier.payload_position_measured, identifier.payload_orientation_measured, identifier.hub_rate_measured = y[
            k
        ]
        identifier.step(t[k], 1 / 60)
        for name in ("detected", "critical_frequency", "critical_damping", "critical_amplitude", "updates"):
            setattr(supervisor, name, getattr(identifier, name))
        supervisor.step(t[k], 1 / 60)
        if supervisor.adapted:
            return t[k] + 1 / 60 - RELEASE, hz_of(supervisor.pendulum_length_estimate)
    return math.inf, math.nan


def filter_bank(t: np.ndarray, y: np.ndarray, u: np.ndarray, decision_time: float) -> tuple[float, float]:
    """The same for the FilterBankSupervisor, told of the let-go at RELEASE."""
    s = FilterBankSupervisor()
    s.decision_time, s.pendulum_release = decision_time, 0.0
    s.initialize(0.0)
    for k in range(len(t)):
        s.pendulum_release = float(t[k] >= RELEASE - 1e-9)
        s.payload_position_measured, s.payload_orientation_measured, s.hub_rate_measured = y[k]
        s.hub_torque = u[k]
        s.step(t[k], 1 / 60)
        if s.adapted:
            return t[k] + 1 / 60 - RELEASE, s.pendulum_frequency
    return math.inf, math.nan


def cramer_rao(t: np.ndarray, y: np.ndarray, durations: tuple[float, ...]) -> list[float]:
    """Relative standard deviation of the swing frequency's bound for each duration after the release."""
    after = t >= RELEASE
    tt, yy = t[after] - RELEASE, y[after]
    fit = tt <= 2.0
    best = None  # the swing's frequency and decay: least squares over a grid
    for f in np.linspace(1.2, 2.8, 641):
        for sigma in np.linspace(-0.6, 0.0, 13):
            basis = np.column_stack(
                [
                    np.exp(sigma * tt[fit]) * np.cos(2 * math.pi * f * tt[fit]),
                    np.exp(sigma * tt[fit]) * np.sin(2 * math.pi * f * tt[fit]),
                    np.ones(fit.sum()),
                ]
            )
            coef = np.linalg.lstsq(basis, yy[fit], rcond=None)[0]
            cost = float(np.sum(((yy[fit] - basis @ coef) / NOISE) ** 2))
            if best is None or cost < best[0]:
                best = (cost, f, sigma, coef[:2])
    _, f0, s0, coef = best
    out = []
    for duration in durations:
        x = np.arange(round(duration * 60)) / 60
        e, c, s = np.exp(s0 * x), np.cos(2 * math.pi * f0 * x), np.sin(2 * math.pi * f0 * x)
        fisher = np.zeros((8, 8))  # frequency, decay, and each channel's two amplitudes
        for i in range(3):
            a, b = coef[:, i]
            d = np.zeros((len(x), 8))
            d[:, 0] = e * x * (-a * s + b * c)
            d[:, 1] = x * e * (a * c + b * s)
            d[:, 2 + 2 * i], d[:, 3 + 2 * i] = e * c, e * s
            fisher += d.T @ d / NOISE[i] ** 2
        out.append(math.sqrt(np.linalg.inv(fisher)[0, 0]) / (2 * math.pi * f0))
    return out


def summary(name: str, rows: list[tuple[float, float, float]]) -> None:
    """rows: (true Hz, adaptation delay, identified Hz)."""
    delay = np.array([r[1] for r in rows])
    error = np.array([100 * (r[2] - r[0]) / r[0] for r in rows])
    print(
        f"{name:34s} adaptation {np.median(delay):.2f} s (worst {np.max(delay):.2f}); frequency error median "
        f"{np.nanmedian(error):+.2f} %, standard deviation {np.nanstd(error, ddof=1):.2f} %, worst "
        f"{np.nanmax(np.abs(error)):.2f} %  ({len(rows)} drops)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=6)
    args = parser.parse_args()
    build_fmus()
    durations = (1.0, 1.3, 1.5, 2.0)
    decisions = (1.0, 1.3, 1.5)
    for quiet, seeds in ((True, 1), (False, args.seeds)):
        label = "without sensor noise" if quiet else f"{seeds} noise seeds"
        drops = [(hz, *record(hz, seed, quiet)) for hz in FREQUENCIES for seed in range(seeds)]
        print(f"{len(FREQUENCIES)} pendulums, 1.5-2.5 Hz, {label}:")
        summary("  ESPRIT + Supervisor", [(hz, *esprit(t, y)) for hz, t, y, u in drops])
        for decision in decisions:
            summary(
                f"  filter bank, decided at {decision:g} s",
                [(hz, *filter_bank(t, y, u, decision)) for hz, t, y, u in drops],
            )
        if quiet:
            for hz, t, y, _u in drops:
                if hz in (1.5, 2.0, 2.5):
                    bounds = ", ".join(
                        f"{100 * b:.2f} % at {d:g} s" for d, b in zip(durations, cramer_rao(t, y, durations))
                    )
                    print(f"  Cramer-Rao bound, {hz} Hz (standard deviation of the frequency): {bounds}")


if __name__ == "__main__":
    main()
