"""TipController: vibration control of paper B's flexible link, designed for the tip mass it is given.

The outer loop of the standard two-loop structure for a flexible link: the MotorServo is the inner
loop, and this controller computes its angle command from the desired tip angle θt* (`reference`),
the measured motor angle θm (encoder) and coupling torque Γ (strain gauges):

    u = u_ref − K (x̂ − x_ref),   x_ref = [θm*, θm*', z*, θt*, θt*'],
    Γ* = m l² θt*'' + ν θt*' + m g l cos θt*   (eq. 1 along the reference)

u_ref = θm* + e* is the feed-forward: the motor angle θm* = θt* + Γ*/c that moves the tip along θt*
against the payload's weight and inertia, plus the error e* the servo's PID runs with to follow it
(its equation along θm*, with the servo integral z* integrated alongside; derivatives by backward
differences of the reference). x̂ is a Kalman estimate of the plant's five states and K the state feedback of
flexfmu.control.tip_design for the design mass m (the link mode damped to `damping_ratio`).

Adaptation: with `mass_valid` true, a `mass_input` that differs from the design mass by more than
`redesign_threshold` (relative) gets the gains of the bank's design nearest it (within 1 %;
flexfmu.control.tip_design.design_bank: masses 1.02**k from 0.2 to 10 kg, stored in the FMU at build
time) and its own value in the feed-forward and the filter's gravity input; the bank
is computed at start-up (about 1.4 s, and 1 s to load python-control) only when a design parameter
differs from the defaults.
The estimate x̂ is in the plant's own coordinates for every mass and is kept. The command moves
from the old design's to the new one's over `blend_time`, both computed from the same estimate,
so that the motor command and the drive torque do not jump. With `mass_input` unconnected (0) the
controller keeps `tip_mass`: the fixed controller.

A design for a mass outside the bank (or for other design parameters) is computed at run time with
python-control's place and dlqe, through numpy's BLAS: its gains, and so the commands, agree
between two BLAS kernels to their last digits only (docs/benchmarks.md), where the bank's stored
designs are the same bits under any kernel.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from ..model import Model
from ..physics.gravity_link import GRAVITY, LINK_DAMPING, LINK_LENGTH, STIFFNESS
from ..variables import Variable

_FEED = ("reference", "motor_angle", "coupling_torque")


class TipController(Model):
    """State-feedback vibration control of the gravity arm's tip, with a Kalman filter, re-designed on line."""

    default_stop_time = 2.0  # 1000 steps: fmpy's simulate_fmu steps at stepSize up to 1000 of them
    fixed_step = 0.002
    sampled = True
    runtime_imports = ("control",)  # a design for a mass the build did not store
    _pending: Any  # what a sample's inputs give, computed once per instant
    _bank: Any  # mass grid index -> TipDesign, built on first use
    _previous: Any  # the design being blended out (None: none)
    variables = (
        Variable(
            "tip_mass",
            "parameter",
            1.69,
            "kg",
            "Tip mass the controller is designed for at the start (gains of the bank's nearest design, within 1 %)",
        ),
        Variable("damping_ratio", "parameter", 0.7, "", "Damping ratio of the link mode in closed loop"),
        Variable("bandwidth_ratio", "parameter", 1.0, "", "Closed-loop link frequency / open-loop link frequency"),
        Variable("link_length", "parameter", LINK_LENGTH, "m", "Link length l"),
        Variable("stiffness", "parameter", STIFFNESS, "N.m/rad", "Rotational stiffness c of the link"),
        Variable("link_damping", "parameter", LINK_DAMPING, "N.m.s/rad", "Viscous damping ν of the tip motion"),
        Variable("gravity", "parameter", GRAVITY, "m/s2", "Acceleration of gravity g"),
        Variable("design_angle", "parameter", math.pi / 4, "rad", "Angle about which gravity is linearised"),
        Variable("servo_inertia", "parameter", 0.12, "kg.m2", "Reflected motor inertia n² J_m of the servo"),
        Variable("servo_friction", "parameter", 0.5, "N.m.s/rad", "Viscous friction b of the servo"),
        Variable("servo_kp", "parameter", 3000.0, "N.m/rad", "Servo proportional gain (as MotorServo)"),
        Variable("servo_ki", "parameter", 15000.0, "N.m/rad", "Servo integral gain, per second"),
        Variable("servo_kd", "parameter", 40.0, "N.m.s/rad", "Servo derivative gain"),
        Variable("encoder_step", "parameter", 2 * math.pi / 4096, "rad", "Encoder quantization (Kalman filter)"),
        Variable("torque_noise", "parameter", 0.05, "N.m", "Strain-gauge noise (Kalman filter)"),
        Variable("disturbance", "parameter", 1.0, "N.m", "Torque disturbance on the link (Kalman filter)"),
        Variable("redesign_threshold", "parameter", 0.005, "", "Relative mass change that brings a new design"),
        Variable("blend_time", "parameter", 0.1, "s", "Time over which the command moves to a new design"),
        Variable("sample_time", "parameter", 0.002, "s", "Sample time; the component must step at it"),
        Variable("reference", "input", math.pi / 2, "rad", "Desired tip angle θt*"),
        Variable("motor_angle", "input", math.pi / 2, "rad", "Measured motor angle θm (encoder)"),
        Variable("coupling_torque", "input", 0.0, "N.m", "Measured coupling torque Γ (strain gauges)"),
        Variable("mass_input", "input", 0.0, "kg", "Identified tip mass (0: none; keep the design)"),
        Variable("mass_valid", "input", True, "", "The identified mass may be used (e.g. converged)"),
        Variable(
            "motor_command", "output", math.pi / 2, "rad", "Motor angle command θm* for the servo", depends_on=_FEED
        ),
        Variable("design_mass", "output", 1.69, "kg", "Tip mass the controller uses (feed-forward; gains within 1 %)"),
        Variable("tip_angle_estimate", "output", math.pi / 2, "rad", "Estimated tip angle θt", depends_on=_FEED),
        Variable("redesigns", "output", 0, "", "Designs switched to since the start"),
    )

    def _settings(self) -> tuple[float, ...]:
        return tuple(
            float(getattr(self, name))
            for name in (
                "damping_ratio",
                "bandwidth_ratio",
                "link_length",
                "stiffness",
                "link_damping",
                "gravity",
                "design_angle",
                "servo_inertia",
                "servo_friction",
                "servo_kp",
                "servo_ki",
                "servo_kd",
                "encoder_step",
                "torque_noise",
                "disturbance",
                "sample_time",
            )
        )

    def _design(self, mass: float):
        """The bank's design nearest `mass` (within 1 %), or one computed for it outside the bank."""
        from ..control.tip_design import GRID_RATIO, design_bank, grid_index, tip_design

        if self._bank is None:
            self._bank = design_bank(0.2, 10.0, GRID_RATIO, *self._settings())
        k = grid_index(mass)
        if k not in self._bank:
            return tip_design(float(mass), *self._settings())
        # the bank's gains, and the mass itself for the feed-forward and the filter's gravity input
        return dataclasses.replace(self._bank[k], mass=float(mass))

    def initialize(self, start_time: float) -> None:
        for name in ("tip_mass", "sample_time", "stiffness", "servo_ki"):
            if not getattr(self, name) > 0:
                raise ValueError(f"parameter {name!r} = {getattr(self, name)!r}: must be > 0")
        if self.blend_time < 0 or self.redesign_threshold < 0:
            raise ValueError("parameters 'blend_time' and 'redesign_threshold' must be >= 0")
        self._bank = None
        self._active = self._design(self.tip_mass)
        self._previous = None  # the design being blended out, and when the blend began
        self._blend_start = 0.0
        self._last_reference = (self.reference, self.reference)  # θt* one and two samples ago
        self.design_mass, self.redesigns = self._active.mass, 0
        self._ref = self._reference(self._active.mass, self.reference)
        self._previous_ref: Any = None
        motor = self._ref[0]
        self._x = [motor, 0.0, self._ref[2], self.reference, 0.0]  # at rest on the reference
        self._pending = None
        self.update_outputs(start_time)

    def _reference(self, mass: float, angle: float, integral: float | None = None) -> list[float]:
        """[θm*(k−1), θm*(k−2), z*]: the motor reference's two last values and the servo integral
        along it, for tip mass `mass`, at rest on the reference angle `angle`; z* is the static
        load's unless `integral` is given."""
        load = self._load(mass, angle, 0.0, 0.0)
        motor = angle + load / self.stiffness
        return [motor, motor, load / self.servo_ki if integral is None else integral]

    def _load(self, mass: float, angle: float, rate: float, acceleration: float) -> float:
        """Γ* = m l² θt*'' + ν θt*' + m g l cos θt*: eq. 1 along the reference."""
        l = self.link_length
        return mass * (l * l * acceleration + self.gravity * l * math.cos(angle)) + self.link_damping * rate

    def _command(
        self, design, ref: list[float], x: list[float], angle: float, rate: float, acceleration: float
    ) -> tuple[float, float, float]:
        """(u, θm*, e*): the command for `design`, and the motor reference and servo error along the
        reference. The servo's error e* = θc* − θm* solves its PID equation along θm*:
        kp e* + ki z* = J θm*'' + (kd + b) θm*' + Γ*, with z*' = e*."""
        ts = self.sample_time
        load = self._load(design.mass, angle, rate, acceleration)
        motor = angle + load / self.stiffness
        motor_rate = (motor - ref[0]) / ts
        motor_acc = (motor - 2 * ref[0] + ref[1]) / (ts * ts)
        force = self.servo_inertia * motor_acc + (self.servo_kd + self.servo_friction) * motor_rate + load
        error = (force - self.servo_ki * ref[2]) / self.servo_kp
        target = (motor, motor_rate, ref[2], angle, rate)
        u = motor + error - sum(k * (xi - ri) for k, xi, ri in zip(design.K, x, target))
        return u, motor, error

    def _corrected(self) -> list[float]:
        """The current estimate x̂ + M (y − C x̂) with the active design's filter."""
        d, x = self._active, self._x
        e_angle = self.motor_angle - x[0]
        e_torque = self.coupling_torque - self.stiffness * (x[0] - x[3])
        return [xi + m[0] * e_angle + m[1] * e_torque for xi, m in zip(x, d.M)]

    def _compute(self, time: float) -> tuple[list[float], float, tuple, tuple | None]:
        """(x̂, u, and the active and the blended-out design's (u, θm*, e*))."""
        x = self._corrected()
        (r1, r2), ts = self._last_reference, self.sample_time
        rate, acceleration = (self.reference - r1) / ts, (self.reference - 2 * r1 + r2) / (ts * ts)
        now = self._command(self._active, self._ref, x, self.reference, rate, acceleration)
        u, old = now[0], None
        if self._previous is not None:
            alpha = min(1.0, (time - self._blend_start) / self.blend_time) if self.blend_time > 0 else 1.0
            old = self._command(self._previous, self._previous_ref, x, self.reference, rate, acceleration)
            u = alpha * u + (1 - alpha) * old[0]
        return x, u, now, old

    def update_outputs(self, time: float) -> None:
        key = (time, self.reference, self.motor_angle, self.coupling_torque)
        if self._pending is None or self._pending[0] != key:
            self._pending = (key, self._compute(time))
        x, u = self._pending[1][:2]
        self.motor_command, self.tip_angle_estimate = u, x[3]

    def _maybe_redesign(self, time: float) -> None:
        m = self.mass_input
        if not (self.mass_valid and m > 0 and math.isfinite(m)):
            return
        if abs(m - self._active.mass) <= self.redesign_threshold * self._active.mass:
            return
        self._previous, self._previous_ref, self._blend_start = self._active, self._ref, time
        self._active = self._design(m)
        # the new design's reference: its own motor reference, and the servo integral moved by the
        # change of the static load it expects, so that its servo error starts where the old one is
        angle = self._last_reference[0]
        change = self._load(self._active.mass, angle, 0.0, 0.0) - self._load(self._previous.mass, angle, 0.0, 0.0)
        self._ref = self._reference(self._active.mass, angle, self._previous_ref[2] + change / self.servo_ki)
        self.design_mass, self.redesigns = self._active.mass, self.redesigns + 1

    def step(self, time: float, step_size: float) -> None:
        if abs(step_size - self.sample_time) > 1e-9:
            raise ValueError(
                f"TipController samples at {self.sample_time:.6g} s; it was stepped with {step_size:.6g} s"
            )
        self.update_outputs(time)
        x, u, now, old = self._pending[1]
        self._pending = None
        ts = self.sample_time
        self._ref = [now[1], self._ref[0], self._ref[2] + ts * now[2]]  # z*' = e*
        if old is not None:
            self._previous_ref = [old[1], self._previous_ref[0], self._previous_ref[2] + ts * old[2]]
        d = self._active
        # the torque the linear model leaves out: gravity about the design angle, with the design's mass
        w = -d.mass * self.gravity * self.link_length * (math.cos(x[3]) + math.sin(self.design_angle) * x[3])
        self._x = [sum(a * xj for a, xj in zip(row, x)) + bu * u + bw * w for row, bu, bw in zip(d.Ad, d.Bu, d.Bw)]
        self._last_reference = (self.reference, self._last_reference[0])
        if self._previous is not None and time + step_size - self._blend_start >= self.blend_time:
            self._previous = self._previous_ref = None
        self._maybe_redesign(time + step_size)
