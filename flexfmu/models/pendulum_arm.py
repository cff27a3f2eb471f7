"""PendulumArm: paper A's very flexible arm on the air bearing, with a pendulum on its payload pad.

The arm is the modal truncation of the fitted finite-element model (flexfmu/physics): the rigid
rotation about the hub and five flexible modes, with modal damping `modal_damping`. The pendulum
hangs from the pad: its bob (mass `bob_fraction` of the pad mass) swings with the pad's lateral
motion Yp at angle φ,

    m_b l² φ'' + m_b l cos φ Yp'' + c_φ φ' + m_b g l sin φ = 0,

and loads the pad through the same coupling (with the bob's centripetal term m_b l sin φ φ'²).
c_φ gives the free pendulum the damping ratio `pendulum_damping` at sqrt(g/l). Locked, the bob
rides on the pad. While locked the pendulum is held at `release_angle`; when `pendulum_release`
rises above 0.5 it is let go from there with zero rate (the drop). With `pendulum_locked` false it
is free from the start at `release_angle`. While `pendulum_lock` is above 0.5 the pendulum is
caught and held again (the arm keeps its motion, the bob's own is lost), with its length changed
to `relocked_length` if that is set; it is let go again when `pendulum_lock` falls below 0.5 with
`pendulum_release` still above it: a second drop, of a pendulum of another length.

Stepping: the linear part (arm, pad, linearized pendulum, held inputs) is advanced exactly by
matrix exponentials; the pendulum's nonlinearity (the difference between the exact accelerations,
from the full mass matrix M(φ), and the linear ones) is integrated with the integrating-factor
(Lawson) fourth-order Runge-Kutta method on substeps of at most `max_substep`. With the pendulum
locked the model is linear and one exponential covers the whole step.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from ..model import Model
from ..physics.flexible_arm import scaled_arm
from ..physics.linear_plant import GRAVITY, plant_matrices
from ..variables import Variable


def _augmented_exponential(A: np.ndarray, B: np.ndarray, h: float) -> np.ndarray:
    n, k = B.shape
    Aa = np.zeros((n + k, n + k))
    Aa[:n, :n], Aa[:n, n:] = A, B
    return expm(Aa * h)


class PendulumArm(Model):
    """Very flexible single-link arm with a pendulum payload on an air bearing (paper A)."""

    variables = (
        Variable("pendulum_length", "parameter", 0.07, "m", "Pendulum length l (1.5 to 2.5 Hz: 0.11 to 0.04 m)"),
        Variable("pendulum_locked", "parameter", True, "", "The pendulum starts locked (a rigid payload)"),
        Variable(
            "release_angle",
            "parameter",
            math.pi / 4,
            "rad",
            "Angle at which the locked pendulum is held and from which it is let go",
        ),
        Variable("modal_damping", "parameter", 0.01, "", "Damping ratio of the arm's flexible modes"),
        Variable("pendulum_damping", "parameter", 0.005, "", "Damping ratio of the free pendulum"),
        Variable("max_substep", "parameter", 0.0045, "s", "Longest integration substep while the pendulum swings"),
        Variable(
            "hub_inertia_factor",
            "parameter",
            1.0,
            "",
            "Hub inertia over the design model's (the fitted arm): a plant off the model",
        ),
        Variable("bending_stiffness_factor", "parameter", 1.0, "", "Beam EI over the design model's"),
        Variable("pad_mass_factor", "parameter", 1.0, "", "Pad mass (and with it the bob's) over the design model's"),
        Variable(
            "relocked_length",
            "parameter",
            0.0,
            "m",
            "Pendulum length once it is caught again (pendulum_lock); 0 keeps pendulum_length",
        ),
        Variable("hub_torque", "input", 0.0, "N.m", "Torque of the hub motor"),
        Variable("tip_force", "input", 0.0, "N", "Lateral force on the payload pad (a disturbance)"),
        Variable("pendulum_release", "input", 0.0, "", "Lets the locked pendulum go when above 0.5"),
        Variable("pendulum_lock", "input", 0.0, "", "Catches and holds the pendulum while above 0.5"),
        Variable("payload_position", "output", 0.0, "m", "Payload position Yp: lateral position of the pad"),
        Variable("payload_orientation", "output", 0.0, "rad", "Payload (pad) orientation"),
        Variable("hub_angle", "output", 0.0, "rad", "Hub angle"),
        Variable("hub_rate", "output", 0.0, "rad/s", "Hub rate"),
        Variable("pendulum_angle", "output", 0.0, "rad", "Pendulum angle φ (for plots only)"),
    )

    def initialize(self, start_time: float) -> None:
        if not self.pendulum_length > 0:
            raise ValueError(f"parameter 'pendulum_length' = {self.pendulum_length!r} m: must be > 0")
        if not self.max_substep > 0:
            raise ValueError(f"parameter 'max_substep' = {self.max_substep!r} s: must be > 0")
        factors = {
            "hub_inertia": self.hub_inertia_factor,
            "bending_stiffness": self.bending_stiffness_factor,
            "pad_mass": self.pad_mass_factor,
        }
        for name, f in factors.items():
            if not (math.isfinite(f) and f > 0):
                raise ValueError(f"parameter '{name}_factor' = {f!r}: give a positive factor (1: the design model)")
        arm = scaled_arm(factors)
        if not (math.isfinite(self.relocked_length) and self.relocked_length >= 0):
            raise ValueError(
                f"parameter 'relocked_length' = {self.relocked_length!r} m: give 0 (unchanged) or a length"
            )
        self._plant_options = dict(modal_damping=self.modal_damping, pendulum_damping=self.pendulum_damping, arm=arm)
        self._locked_plant = plant_matrices(self.pendulum_length, False, **self._plant_options)
        self._free_plant = plant_matrices(self.pendulum_length, True, **self._plant_options)
        self._m = len(self._locked_plant.modal.tip)
        self._tip = self._locked_plant.modal.tip
        self._Mqinv = np.linalg.inv(self._locked_plant.M)  # the arm block, with the bob on the pad
        self._tip_Mq = self._tip @ self._Mqinv
        self._tip_Mq_tip = float(self._tip_Mq @ self._tip)
        self._M0inv = np.linalg.inv(self._free_plant.M)
        self._free = not self.pendulum_locked
        n = self._m + (1 if self._free else 0)
        self._x = np.zeros(2 * n)
        if self._free:
            self._x[self._m] = self.release_angle
        self._cache: dict = {}
        self._set_outputs()

    # -- the nonlinear remainder of the free pendulum -------------------------------------------------
    def _remainder(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Exact minus linear accelerations of the free system at state x (zero at φ = 0 rest).

        The exact mass matrix differs from the linear one only in the coupling b = m_b l cos φ t, so
        it is solved by block elimination with the arm block's inverse computed once.
        """
        p = self._free_plant
        m, n = self._m, self._m + 1
        pos, vel = x[:n], x[n:]
        phi, dphi = pos[m], vel[m]
        mb, l = p.bob_mass, p.length
        force = p.F @ u - p.C @ vel - p.K @ pos
        linear = self._M0inv @ force
        force[m] += mb * GRAVITY * l * (phi - math.sin(phi))
        force[:m] += mb * l * math.sin(phi) * dphi * dphi * self._tip
        b = mb * l * math.cos(phi)
        fq = force[:m]
        accel_phi = (force[m] - b * (self._tip_Mq @ fq)) / (mb * l * l - b * b * self._tip_Mq_tip)
        exact = np.empty(n)
        exact[:m] = self._Mqinv @ (fq - b * accel_phi * self._tip)
        exact[m] = accel_phi
        return exact - linear

    def _exponentials(self, free: bool, h: float) -> tuple[np.ndarray, np.ndarray]:
        key = (free, round(h, 12))
        if key not in self._cache:
            A, B = (self._free_plant if free else self._locked_plant).first_order()
            self._cache[key] = (_augmented_exponential(A, B, h), _augmented_exponential(A, B, h / 2))
        return self._cache[key]

    def _advance(self, h: float) -> None:
        u = np.array([self.hub_torque, self.tip_force])
        z = np.concatenate([self._x, u])
        size = len(self._x)
        if not self._free:
            E, _ = self._exponentials(False, h)
            self._x = (E @ z)[:size]
            return
        substeps = max(1, math.ceil(h / self.max_substep - 1e-9))
        hs = h / substeps
        E, Eh = self._exponentials(True, hs)
        half = size // 2

        def N(state: np.ndarray) -> np.ndarray:
            out = np.zeros_like(state)
            out[half:size] = self._remainder(state[:size], u)
            return out

        for _ in range(substeps):
            k1 = N(z)
            a = Eh @ (z + 0.5 * hs * k1)
            k2 = N(a)
            b = Eh @ z + 0.5 * hs * k2
            k3 = N(b)
            c = E @ z + hs * (Eh @ k3)
            k4 = N(c)
            z = E @ z + hs / 6 * (E @ k1 + 2 * (Eh @ (k2 + k3)) + k4)
        self._x = z[:size]

    def _release(self) -> None:
        m = self._m
        q, dq = self._x[:m], self._x[m:]
        self._x = np.concatenate([q, [self.release_angle], dq, [0.0]])
        self._free = True

    def _lock(self) -> None:
        """Catch the pendulum: the arm's modal state stays, the bob rides on the pad again."""
        m = self._m
        self._x = np.concatenate([self._x[:m], self._x[m + 1 : 2 * m + 1]])
        self._free = False
        if self.relocked_length > 0 and self.relocked_length != self._free_plant.length:
            self._free_plant = plant_matrices(self.relocked_length, True, **self._plant_options)
            self._M0inv = np.linalg.inv(self._free_plant.M)
            self._cache = {key: value for key, value in self._cache.items() if not key[0]}

    def _set_outputs(self) -> None:
        m = self._m
        n = m + (1 if self._free else 0)
        q, dq = self._x[:m], self._x[n : n + m]
        modal = self._locked_plant.modal
        self.payload_position = float(modal.tip @ q)
        self.payload_orientation = float(modal.slope @ q)
        self.hub_angle = float(modal.hub @ q)
        self.hub_rate = float(modal.hub @ dq)
        self.pendulum_angle = float(self._x[m]) if self._free else self.release_angle

    def step(self, time: float, step_size: float) -> None:
        if self._free and self.pendulum_lock > 0.5:
            self._lock()
        elif not self._free and self.pendulum_release > 0.5 and self.pendulum_lock <= 0.5:
            self._release()
        self._advance(step_size)
        if not np.all(np.isfinite(self._x)):
            raise FloatingPointError(f"the arm's state diverged at t={time + step_size:.6g} s")
        self._set_outputs()
