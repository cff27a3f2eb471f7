"""How much slower a large swing runs than the linear pendulum root, under the rigid design.

ESPRIT sees the pendulum swinging at tens of degrees, and a large swing is slower than the linear
closed loop of eq. 13: for a pendulum hanging from a fixed point by 1 − θ²/16 at amplitude θ, and
on the pad, which moves with it, by more. Here the coefficient c of f(θ) = f_linear (1 − c θ²) is
measured on the nonlinear models themselves (PendulumArm, the vision and hub-rate Sensors without
noise, the rigid LqgController; the paper's rates and 30 ms vision delay): the pendulum is let go at
`release_angle` for pendulums of 1.5, 2.0 and 2.5 Hz, and c is fitted by least squares to every
swing cycle's frequency (between upward zero crossings of the pendulum angle) against its amplitude.
It is the model's knowledge, like eq. 13: on hardware it carries the model's error. It lives with the
models it runs (the design, flexfmu/control, takes c as a number and never imports the models); the
supervisor's FMU stores it at build time (flexfmu/precompute.py).
"""

from __future__ import annotations

import math

import numpy as np

from ..precompute import precomputed

FREQUENCIES_HZ = (1.5, 2.0, 2.5)


def _rigid_loop(length: float, release_angle: float, position_weight: float):
    """The closed loop of plain models (noise-free sensors, the paper's rates and 30 ms vision delay)
    with the pendulum of `length` free from `release_angle` at t = 0, under the rigid design."""
    from .lqg_controller import LqgController
    from .pendulum_arm import PendulumArm
    from .pendulum_loop import PendulumLoop
    from .sensor import Sensor

    arm = PendulumArm()
    arm.pendulum_length, arm.release_angle, arm.pendulum_locked = length, release_angle, False
    controller = LqgController()
    # only the rigid design runs (design_length stays 0); one dynamic design is the least the bank holds
    controller.position_weight, controller.design_lengths = position_weight, "0.0621"
    sensors = [Sensor(), Sensor(), Sensor()]
    for sensor, delay in zip(sensors, (0.03, 0.03, 0.0)):
        sensor.sample_period, sensor.delay = 1 / 60, delay
    loop = PendulumLoop(arm, sensors[0], sensors[1], sensors[2], controller)
    loop.initialize()
    return loop


def _swing(
    length: float, release_angle: float, position_weight: float, duration: float
) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and pendulum angles (rad) at 60 Hz of a free swing under the rigid design."""
    loop = _rigid_loop(length, release_angle, position_weight)
    times, angles = [], []

    def record(t: float) -> None:
        times.append(t)
        angles.append(loop.arm.pendulum_angle)

    loop.run(duration, record)
    return np.array(times), np.array(angles)


def cycles(times: np.ndarray, angles: np.ndarray) -> list[tuple[float, float]]:
    """(frequency Hz, amplitude rad) of each full cycle between upward zero crossings."""
    rising = np.flatnonzero((angles[:-1] < 0) & (angles[1:] >= 0))
    crossings = times[rising] + (times[rising + 1] - times[rising]) * -angles[rising] / (
        angles[rising + 1] - angles[rising]
    )
    out = []
    for a, b in zip(crossings[:-1], crossings[1:]):
        inside = (times >= a) & (times < b)
        out.append((1 / (b - a), float(np.max(np.abs(angles[inside])))))
    return out


@precomputed
def slowdown_coefficient(
    position_weight: float = 0.15, release_angle: float = math.pi / 4, duration: float = 4.0
) -> float:
    """c in f(θ) = f_linear (1 − c θ²) for the rigid design's pendulum root (see the module)."""
    from ..control.roots import length_of, rigid_design_roots

    roots = rigid_design_roots(position_weight)
    x, y = [], []
    for hz in FREQUENCIES_HZ:
        length = length_of(hz)
        linear = float(np.interp(hz, roots[:, 0], roots[:, 2]))
        for f, amplitude in cycles(*_swing(length, release_angle, position_weight, duration)):
            x.append(amplitude**2)
            y.append(1 - f / linear)
    xs, ys = np.array(x), np.array(y)
    return float(xs @ ys / (xs @ xs))


@precomputed
def filter_bank_slowdown(
    decision_time: float = 1.3,
    torque_noise: float = 0.0005,
    bob_noise: float = 0.002,
    position_weight: float = 0.15,
    release_angle: float = math.pi / 4,
) -> float:
    """c in f(θ) = f_linear (1 − c θ²) as the filter bank sees a swing (flexfmu/control/filter_bank.py,
    the FilterBankSupervisor's identification): its least-cost frequency against sqrt(g/l) and its
    own estimate θ of the swing's amplitude, `decision_time` after the let-go, for pendulums of
    FREQUENCIES_HZ let go at `release_angle` under the rigid design, without sensor noise. It holds
    both the swing's slowdown and how far the linear filters' angle estimate falls short of a large
    swing (about 0.85 of it at 45 deg)."""
    from ..control.filter_bank import AMPLITUDE_WINDOW, Identification, bank
    from ..control.roots import length_of

    x, y = [], []
    for hz in FREQUENCIES_HZ:
        loop = _rigid_loop(length_of(hz), release_angle, position_weight)
        controller = loop.controller
        run = Identification(bank(torque_noise, bob_noise), round(decision_time * 60), round(AMPLITUDE_WINDOW * 60))

        def sample(t: float) -> None:  # what the controller measured and commanded at the sample just taken
            if not run.done:
                run.update(
                    np.array(
                        [
                            controller.payload_position_measured,
                            controller.payload_orientation_measured,
                            controller.hub_rate_measured,
                        ]
                    ),
                    controller.hub_torque,
                )

        loop.run(decision_time + 0.05, sample)
        swing, theta = run.result()
        if not run.done or math.isnan(swing):
            raise RuntimeError(f"the filter bank identified no {hz} Hz pendulum let go at {release_angle} rad")
        x.append(theta**2)
        y.append(1 - swing / hz)
    xs, ys = np.array(x), np.array(y)
    return float(xs @ ys / (xs @ xs))
