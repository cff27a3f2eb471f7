"""GravityArm: the single flexible link of paper B moving in a vertical plane (eqs 1-2).

    m l^2 θt'' + ν θt' + m g l cos θt = Γ + τ_tip,      Γ = c (θm − θt)

θm is the motor angle at the base. The master holds inputs over a communication step; a held θm
would make Γ jump at every sample (an error of c θm' Ts, a tenth of Γ at 2 ms), so within a step
θm is extrapolated with the motor rate input: θm(t) = θm + θm' (t − t_k). θt is the tip angle, Γ the coupling torque the strain gauges measure, τ_tip an external torque at the
tip (the hit of experiment 3). The tip mass is the parameter `tip_mass` plus the input
`added_mass` (an object grasped, > 0, or released, < 0). Angles are measured from the horizontal.
Within a step the ODE is integrated with `substeps` classical Runge-Kutta steps (how many are
enough: docs/paper_b.md). At the start the
link rests in static equilibrium, c (θm − θt) = m g l cos θt, solved by Newton's method.
The defaults are Table 1 of the paper (flexfmu/physics/gravity_link.py).

Its continuous states are (θt, θt'): its FMU offers Model Exchange too, where the importer
integrates them, and θm is extrapolated in the same way from the time it was set.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..integrate import rk4
from ..model import Model
from ..physics.gravity_link import GRAVITY, LINK_DAMPING, LINK_LENGTH, STIFFNESS
from ..variables import Variable


class GravityArm(Model):
    """Single flexible link with a tip mass, moving under gravity (paper B, eqs 1-2)."""

    variables = (
        Variable("tip_mass", "parameter", 1.690, "kg", "Tip (payload) mass m at the start"),
        Variable("link_length", "parameter", LINK_LENGTH, "m", "Link length l"),
        Variable("stiffness", "parameter", STIFFNESS, "N.m/rad", "Rotational stiffness c of the link"),
        Variable("damping", "parameter", LINK_DAMPING, "N.m.s/rad", "Viscous damping ν of the tip motion"),
        Variable("gravity", "parameter", GRAVITY, "m/s2", "Acceleration of gravity g"),
        Variable("substeps", "parameter", 2, "", "Runge-Kutta steps per communication step"),
        Variable("motor_angle", "input", math.pi / 2, "rad", "Motor angle θm at the base of the link"),
        Variable("motor_rate", "input", 0.0, "rad/s", "Motor rate θm', to extrapolate θm within a step"),
        Variable("added_mass", "input", 0.0, "kg", "Mass added to the tip mass (grasped > 0, released < 0)"),
        Variable("tip_torque", "input", 0.0, "N.m", "External torque applied at the tip"),
        Variable("tip_angle", "output", 0.0, "rad", "Tip angle θt"),
        Variable("tip_rate", "output", 0.0, "rad/s", "Tip angular rate θt'"),
        Variable(
            "coupling_torque",
            "output",
            0.0,
            "N.m",
            "Coupling torque Γ = c (θm − θt) at the base",
            depends_on=("motor_angle",),
        ),
        Variable(
            "actual_tip_mass",
            "output",
            0.0,
            "kg",
            "The tip mass in effect (for evaluation only)",
            depends_on=("added_mass",),
        ),
    )

    continuous_states = ("tip_angle", "tip_rate")

    def mass(self) -> float:
        return self.tip_mass + self.added_mass

    def initialize(self, start_time: float) -> None:
        for name in ("link_length", "stiffness"):
            if not getattr(self, name) > 0:
                raise ValueError(f"parameter {name!r} = {getattr(self, name)!r}: must be > 0")
        if not self.mass() > 0:
            raise ValueError(f"tip mass {self.mass()!r} kg (tip_mass + added_mass) must be > 0")
        if int(self.substeps) < 1:
            raise ValueError(f"parameter 'substeps' = {self.substeps}: must be >= 1")
        self.tip_angle = self.static_tip_angle(self.motor_angle)
        self.tip_rate = 0.0
        self.update_outputs(start_time)

    def static_tip_angle(self, motor_angle: float) -> float:
        """θt with c (θm − θt) = m g l cos θt."""
        c, w = self.stiffness, self.mass() * self.gravity * self.link_length
        theta = motor_angle
        for _ in range(50):
            f = c * (motor_angle - theta) - w * math.cos(theta)
            df = -c + w * math.sin(theta)
            step = f / df
            theta -= step
            if abs(step) < 1e-15:
                break
        return theta

    def _derivatives(self, s: float, x: Sequence[float]) -> tuple[float, float]:
        """(θt', θt'') s seconds into the step."""
        theta, rate = x
        m, l = self.mass(), self.link_length
        gamma = self.stiffness * (self.motor_angle + self.motor_rate * s - theta)
        acc = (gamma + self.tip_torque - self.damping * rate - m * self.gravity * l * math.cos(theta)) / (m * l * l)
        return rate, acc

    def derivatives(self, time: float, inputs_time: float) -> tuple[float, float]:
        """(θt', θt''): Model Exchange's right-hand side, θm extrapolated from when it was set, as
        within a step."""
        if not self.mass() > 0:
            raise ValueError(f"tip mass {self.mass()!r} kg (tip_mass + added_mass) must be > 0")
        return self._derivatives(time - inputs_time, (self.tip_angle, self.tip_rate))

    def update_outputs(self, time: float) -> None:
        self.coupling_torque = self.stiffness * (self.motor_angle - self.tip_angle)
        self.actual_tip_mass = self.mass()

    def step(self, time: float, step_size: float) -> None:
        if not self.mass() > 0:
            raise ValueError(f"tip mass {self.mass()!r} kg (tip_mass + added_mass) must be > 0")
        self.tip_angle, self.tip_rate = rk4(
            self._derivatives, (self.tip_angle, self.tip_rate), step_size, int(self.substeps)
        )
        self.update_outputs(time + step_size)
