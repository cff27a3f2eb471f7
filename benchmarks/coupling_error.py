"""The coupling error of co-simulating paper B experiment 1, measured against a monolithic reference.

Runs systems/paper_b/experiment1.ssd with our master, Gauss-Seidel (the default) and Jacobi (how
Ecos, fmucontainer and libcosim couple), every component at 2, 1 and 0.5 ms, and compares each run
with a monolithic reference of the same model classes: MotorServo's and GravityArm's equations as
one right-hand side, integrated by scipy's solve_ivp (DOP853, rtol 1e-10, atol 1e-12) over every
communication step with the command held as the Trajectory delivers it. The reference's encoder,
strain gauge and algebraic identifier are the same model classes, fed at their 2 ms samples with
the reference's exact motor angle and coupling torque.

Prints, per scheme and step: the max and RMS error of the motor angle, the tip angle and the
coupling torque (the value passed to the motor), the algebraic identifier's time to 5 %, and its
final estimate's largest difference from the reference's over the seeds.

    python benchmarks/coupling_error.py [--stop 5]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from fractions import Fraction
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from flexfmu.api import build_and_load
from flexfmu.master.run import execute
from flexfmu.models import AlgebraicMassIdentifier, GravityArm, IncrementalEncoder, MotorServo, Sensor, Trajectory
from flexfmu.reports.paper_b import convergence_time

EXPERIMENT1 = Path(__file__).resolve().parent.parent / "systems" / "paper_b" / "experiment1.ssd"
STEPS = (Fraction(1, 500), Fraction(1, 1000), Fraction(1, 2000))
SAMPLE = Fraction(1, 500)  # the identifiers' and the strain gauge's sample period


def _model(cls: type, parameters: dict) -> object:
    model = cls()
    for name, value in parameters.items():
        setattr(model, name, value)
    return model


def reference(desc, step: Fraction, stop: float) -> dict[str, np.ndarray]:
    """The monolithic run: time, motor angle, tip angle and coupling torque on the grid of `step`."""
    p = {name: spec.parameters for name, spec in desc.components.items()}
    trajectory = _model(Trajectory, p["trajectory"])
    motor, arm = _model(MotorServo, p["motor"]), _model(GravityArm, p["arm"])
    trajectory.initialize(0.0)
    motor.angle_command = trajectory.angle_command
    arm.motor_angle = motor.angle_command
    arm.initialize(0.0)
    motor.load_torque = arm.coupling_torque
    motor.initialize(0.0)
    m, l, c = arm.mass(), arm.link_length, arm.stiffness

    def rhs(t: float, x: np.ndarray, command: float, tip_torque: float) -> list[float]:
        angle, rate, integral, theta, theta_rate = x
        gamma = c * (angle - theta)
        motor.angle_command, motor.load_torque = command, gamma
        d_angle, d_rate, d_integral = motor._dynamics()[0](0.0, (angle, rate, integral))
        acc = (gamma + tip_torque - arm.damping * theta_rate - m * arm.gravity * l * math.cos(theta)) / (m * l * l)
        return [d_angle, d_rate, d_integral, theta_rate, acc]

    h = float(step)
    n = int(round(stop / h))
    x = np.array([motor.motor_angle, motor.motor_rate, motor._integral, arm.tip_angle, arm.tip_rate])
    rows = np.empty((n + 1, 4))
    rows[0] = (0.0, x[0], x[3], c * (x[0] - x[3]))
    for k in range(n):
        t = k * h
        command, tip_torque = trajectory.command_at(t)
        x = solve_ivp(rhs, (t, t + h), x, method="DOP853", rtol=1e-10, atol=1e-12, args=(command, tip_torque)).y[:, -1]
        rows[k + 1] = ((k + 1) * h, x[0], x[3], c * (x[0] - x[3]))
    return {"time": rows[:, 0], "motor": rows[:, 1], "tip": rows[:, 2], "coupling": rows[:, 3]}


def identified(desc, ref: dict[str, np.ndarray], step: Fraction, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The encoder, the strain gauge (noise seed `seed`) and the algebraic identifier, the same
    model classes, at their 2 ms samples fed with the reference's exact signals: (times, estimates)."""
    p = {name: spec.parameters for name, spec in desc.components.items()}
    encoder, gauge = _model(IncrementalEncoder, p["encoder"]), _model(Sensor, {**p["strain_gauge"], "seed": seed})
    algebraic = _model(AlgebraicMassIdentifier, p["algebraic"])
    every = int(SAMPLE / step)
    samples = np.column_stack([ref[k] for k in ("time", "motor", "tip", "coupling")])[::every]
    estimates = []
    for i, (t, angle, _, gamma) in enumerate(samples):
        encoder.true_angle, gauge.true_value = angle, gamma
        if i == 0:
            encoder.initialize(t)
            gauge.initialize(t)
        encoder.update_outputs(t)
        gauge.update_outputs(t)
        algebraic.motor_angle, algebraic.coupling_torque = encoder.measured_angle, gauge.measured_value
        if i == 0:
            algebraic.initialize(t)
        algebraic.update_outputs(t)
        estimates.append(algebraic.mass_estimate)
        for model in (encoder, gauge, algebraic):
            model.step(t, float(SAMPLE))
    return samples[:, 0], np.array(estimates)


def cosimulation(desc, algorithm: str, step: Fraction, seed: int) -> dict[str, np.ndarray]:
    components = {n: dataclasses.replace(s, step=step) for n, s in desc.components.items()}
    components["strain_gauge"] = dataclasses.replace(
        components["strain_gauge"], parameters={**components["strain_gauge"].parameters, "seed": seed}
    )
    run = execute(dataclasses.replace(desc, algorithm=algorithm, base_step=step, components=components))
    return {
        "time": run.time,
        "motor": np.asarray(run["motor.motor_angle"]),
        "tip": np.asarray(run["arm.tip_angle"]),
        "coupling": np.asarray(run["arm.coupling_torque"]),
        "estimate": np.asarray(run["algebraic.mass_estimate"]),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--stop", type=float, default=5.0, help="simulated seconds (default 5: the move and after)")
    parser.add_argument("--seeds", type=int, default=5, help="strain-gauge noise seeds for the identification time")
    args = parser.parse_args()
    desc = build_and_load(EXPERIMENT1, stop_time=args.stop)
    mass = float(desc.components["arm"].parameters["tip_mass"])
    print(
        f"paper B experiment 1, {mass} kg, 0 .. {args.stop:g} s, seed 0; errors against the monolithic reference "
        "(motor and tip angle in mrad, coupling torque in N.m); the algebraic identifier's time to 5 %, median and "
        f"range over {args.seeds} strain-gauge seeds, its median change against the reference's, and the largest "
        "difference of its final estimate from the reference's"
    )
    print(
        f"{'scheme':<13} {'step':>6} | {'motor max':>9} {'rms':>7} | {'tip max':>8} {'rms':>7} | "
        f"{'coupling max':>12} {'rms':>7} | {'to 5 %, median (range)':>24} {'change':>7} | final estimate, max"
    )
    for step in STEPS:
        started = time.perf_counter()
        ref = reference(desc, step, args.stop)
        ref_runs = [identified(desc, ref, step, seed) for seed in range(args.seeds)]
        ref_times = [convergence_time(*run, mass, 0.05) for run in ref_runs]
        took = time.perf_counter() - started
        print(
            f"{'reference':<13} {float(step) * 1e3:4.1f}ms | {'':>57} | {_times(ref_times)} ({took:.0f} s to compute)"
        )
        for algorithm in ("gauss-seidel", "jacobi"):
            times, finals = [], []
            for seed in range(args.seeds):
                run = cosimulation(desc, algorithm, step, seed)
                assert np.allclose(run["time"], ref["time"], atol=1e-12)
                times.append(convergence_time(run["time"], run["estimate"], mass, 0.05))
                finals.append(abs(run["estimate"][-1] - ref_runs[seed][1][-1]))
                if seed == 0:
                    cells = []
                    for name, scale in (("motor", 1e3), ("tip", 1e3), ("coupling", 1.0)):
                        error = (run[name] - ref[name]) * scale
                        cells.append(f"{np.abs(error).max():9.4f} {np.sqrt(np.mean(error**2)):7.4f}")
            change = np.median([(a - b) / b for a, b in zip(times, ref_times)]) * 100
            print(
                f"{algorithm:<13} {float(step) * 1e3:4.1f}ms | {cells[0]} | {cells[1][1:]} | "
                f"{cells[2]:>20} | {_times(times)} {change:+6.1f}% | final estimate {max(finals):.4f} kg"
            )
    return 0


def _times(times: list[float]) -> str:
    return f"{np.median(times):.3f} s ({min(times):.3f}-{max(times):.3f})".rjust(24)


if __name__ == "__main__":
    sys.exit(main())
