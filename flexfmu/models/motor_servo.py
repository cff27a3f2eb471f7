"""MotorServo: the base motor of paper B's arm under a position loop, loaded by the link.

Reflected to the link side of the gear (ratio n, so motor-side inertia J_m appears as n² J_m):

    J θm'' = sat(τ, ±torque_limit) − b θm' − Γ,   τ = kp e + ki ∫e − kd θm',   e = θm* − θm

with θm* the commanded motor angle and Γ the coupling torque of the link. Integrated with
`substeps` Runge-Kutta steps per communication step (inputs held; how many are enough:
docs/paper_b.md). The integral state stops
growing while the torque saturates (anti-windup). In blocked mode (`blocked` true, experiment
type 3) the motor angle is held exactly at `blocked_angle` whatever the load.
The identifiers do not depend on this model, as in the paper.
"""

from __future__ import annotations

import math

from ..integrate import rk4
from ..model import Model
from ..variables import Variable


class MotorServo(Model):
    """Geared DC motor under PID position control with a torque limit, loaded by the link."""

    variables = (
        Variable("rotor_inertia", "parameter", 1.2e-5, "kg.m2", "Motor rotor inertia J_m (motor side)"),
        Variable("gear_ratio", "parameter", 100.0, "", "Gear reduction n"),
        Variable("viscous_friction", "parameter", 0.5, "N.m.s/rad", "Viscous friction b (link side)"),
        Variable("kp", "parameter", 3000.0, "N.m/rad", "Proportional gain of the position loop (link side)"),
        Variable("ki", "parameter", 15000.0, "N.m/rad", "Integral gain of the position loop, per second"),
        Variable("kd", "parameter", 40.0, "N.m.s/rad", "Derivative gain (on the motor rate)"),
        Variable("torque_limit", "parameter", 80.0, "N.m", "Largest torque the drive delivers (link side)"),
        Variable("blocked", "parameter", False, "", "Hold the motor at blocked_angle (experiment type 3)"),
        Variable("blocked_angle", "parameter", 0.0, "rad", "Angle at which a blocked motor is held"),
        Variable("substeps", "parameter", 2, "", "Runge-Kutta steps per communication step"),
        Variable("angle_command", "input", math.pi / 2, "rad", "Commanded motor angle θm*"),
        Variable("load_torque", "input", 0.0, "N.m", "Coupling torque Γ of the link, loading the motor"),
        Variable("motor_angle", "output", 0.0, "rad", "Motor angle θm (link side of the gear)"),
        Variable("motor_rate", "output", 0.0, "rad/s", "Motor rate θm' (link side)"),
        Variable("drive_torque", "output", 0.0, "N.m", "Torque delivered by the drive (link side)"),
    )

    def inertia(self) -> float:
        return self.rotor_inertia * self.gear_ratio**2

    def initialize(self, start_time: float) -> None:
        if not self.inertia() > 0:
            raise ValueError("rotor_inertia and gear_ratio must give a positive reflected inertia")
        if not self.torque_limit > 0:
            raise ValueError(f"parameter 'torque_limit' = {self.torque_limit!r}: must be > 0")
        self.motor_angle = self.blocked_angle if self.blocked else self.angle_command
        self.motor_rate = 0.0
        # start in equilibrium: the integral holds the static load
        self._integral = self.load_torque / self.ki if self.ki else 0.0
        self.drive_torque = self.load_torque

    def _dynamics(self) -> tuple:
        """(derivatives(s, x), torque(angle, rate, integral)) with the parameters and inputs of now
        bound: the integrator evaluates them 4 times per substep."""
        kp, ki, kd, limit = self.kp, self.ki, self.kd, self.torque_limit
        command, friction, load, inertia = self.angle_command, self.viscous_friction, self.load_torque, self.inertia()

        def torque(angle: float, rate: float, integral: float) -> float:
            tau = kp * (command - angle) + ki * integral - kd * rate
            return max(-limit, min(limit, tau))

        def derivatives(s: float, x: tuple[float, float, float]) -> tuple[float, float, float]:
            angle, rate, integral = x
            tau = torque(angle, rate, integral)
            acc = (tau - friction * rate - load) / inertia
            error = command - angle
            saturated = abs(tau) >= limit and tau * error > 0
            return rate, acc, 0.0 if saturated else error

        return derivatives, torque

    def step(self, time: float, step_size: float) -> None:
        if self.blocked:
            self.motor_angle, self.motor_rate, self.drive_torque = self.blocked_angle, 0.0, self.load_torque
            return
        derivatives, torque = self._dynamics()
        x = rk4(derivatives, (self.motor_angle, self.motor_rate, self._integral), step_size, int(self.substeps))
        self.motor_angle, self.motor_rate, self._integral = x
        self.drive_torque = torque(*x)
