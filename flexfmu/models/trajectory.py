"""Trajectory: the motor commands and tip disturbances of paper B's three experiment types.

Angles from the horizontal; 90 deg is the vertical pose.
  type 1: point to point from `start_angle` to `end_angle` in `duration`, beginning at `start_time`,
          along the fourth-order polynomial s(τ) = 4τ³ − 3τ⁴, τ = (t − start_time)/duration:
          zero velocity at both ends and zero acceleration at the start.
  type 2: the sinusoid θ = mid + half cos(2π (t − start_time)/period) between start_angle and
          end_angle (period 4 s), starting at start_angle with zero velocity.
  type 3: the motor is held at 0 (blocked), and the tip is hit by a torque pulse of `hit_torque`
          lasting `hit_duration` from `hit_time`.
"""

from __future__ import annotations

import math

from ..model import Model
from ..variables import Variable


class Trajectory(Model):
    """Motor angle command and tip hit of paper B's experiment types 1, 2 and 3."""

    variables = (
        Variable("experiment", "parameter", 1, "", "Experiment type: 1 point to point, 2 sinusoid, 3 blocked and hit"),
        Variable("start_angle", "parameter", math.pi / 2, "rad", "Angle at the start (90 deg: vertical)"),
        Variable("end_angle", "parameter", math.pi / 4, "rad", "Angle at the end of the motion"),
        Variable("start_time", "parameter", 0.0, "s", "Time at which the motion begins"),
        Variable("duration", "parameter", 2.0, "s", "Duration of the point-to-point motion (type 1)"),
        Variable("period", "parameter", 4.0, "s", "Period of the sinusoid (type 2)"),
        Variable("hit_time", "parameter", 0.2, "s", "Time of the tip hit (type 3)"),
        Variable("hit_duration", "parameter", 0.01, "s", "Duration of the tip hit (type 3)"),
        Variable("hit_torque", "parameter", 2.0, "N.m", "Torque of the tip hit (type 3)"),
        Variable("angle_command", "output", 0.0, "rad", "Commanded motor angle θm*"),
        Variable("tip_torque", "output", 0.0, "N.m", "External torque on the tip (the hit of type 3)"),
    )

    def initialize(self, start_time: float) -> None:
        if self.experiment not in (1, 2, 3):
            raise ValueError(f"parameter 'experiment' = {self.experiment}: give 1, 2 or 3")
        for name in ("duration", "period", "hit_duration"):
            if not getattr(self, name) > 0:
                raise ValueError(f"parameter {name!r} = {getattr(self, name)!r}: must be > 0")
        self._set(start_time)

    def command_at(self, t: float) -> tuple[float, float]:
        """(motor angle command, tip torque) at time t."""
        a, b = self.start_angle, self.end_angle
        if self.experiment == 1:
            tau = min(max((t - self.start_time) / self.duration, 0.0), 1.0)
            return a + (b - a) * (4 * tau**3 - 3 * tau**4), 0.0
        if self.experiment == 2:
            phase = max(t - self.start_time, 0.0) / self.period
            return 0.5 * (a + b) + 0.5 * (a - b) * math.cos(2 * math.pi * phase), 0.0
        hit = self.hit_torque if self.hit_time - 1e-9 <= t < self.hit_time + self.hit_duration - 1e-9 else 0.0
        return 0.0, hit

    def _set(self, t: float) -> None:
        self.angle_command, self.tip_torque = self.command_at(t)

    def step(self, time: float, step_size: float) -> None:
        self._set(time + step_size)
