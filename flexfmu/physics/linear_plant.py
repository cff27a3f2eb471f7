"""The linearised arm of paper A: the modal truncation of the beam (flexible_arm.py) with the pad, and
the pendulum on it, free or locked, in second-order form. The simulator (flexfmu/models/pendulum_arm.py)
steps it exactly and adds the pendulum's nonlinearity; the controller design (flexfmu/control/lqg.py)
takes it as its model."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .flexible_arm import DEFAULT_ARM, ArmProperties, ModalModel, modal_model

GRAVITY = 9.81
MODES = 6  # the rigid rotation and five flexible modes


@dataclass(frozen=True)
class PlantMatrices:
    """Second-order form M x'' + C x' + K x = F u of the arm (and the pendulum when free).

    Coordinates: the modal coordinates q (and φ when free); inputs u = [hub torque, tip force].
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    F: np.ndarray
    modal: ModalModel
    free: bool
    bob_mass: float
    length: float

    def first_order(self) -> tuple[np.ndarray, np.ndarray]:
        """A, B of x' = A x + B u with x = [coordinates, rates]."""
        n = self.M.shape[0]
        Minv = np.linalg.inv(self.M)
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ self.K, -Minv @ self.C]])
        B = np.vstack([np.zeros((n, self.F.shape[1])), Minv @ self.F])
        return A, B

    def bob_force(self) -> np.ndarray:
        """First-order input column of a lateral force on the bob (the pad's, when locked)."""
        n = self.M.shape[0]
        f = np.zeros(n)
        f[: len(self.modal.tip)] = self.modal.tip
        if self.free:
            f[-1] = self.length
        return np.concatenate([np.zeros(n), np.linalg.solve(self.M, f)])

    def outputs(self) -> tuple[np.ndarray, list[str]]:
        """C of y = C x for payload position, payload orientation, hub angle, hub rate (and φ, φ')."""
        n = self.M.shape[0]
        m = len(self.modal.tip)
        rows, names = [], []

        def row(coeff: np.ndarray, rate: bool) -> np.ndarray:
            r = np.zeros(2 * n)
            r[(n if rate else 0) : (n if rate else 0) + m] = coeff
            return r

        rows += [
            row(self.modal.tip, False),
            row(self.modal.slope, False),
            row(self.modal.hub, False),
            row(self.modal.hub, True),
        ]
        names += ["payload_position", "payload_orientation", "hub_angle", "hub_rate"]
        if self.free:
            for rate, name in ((False, "pendulum_angle"), (True, "pendulum_rate")):
                r = np.zeros(2 * n)
                r[(n if rate else 0) + m] = 1.0
                rows.append(r)
                names.append(name)
        return np.array(rows), names


def plant_matrices(
    length: float,
    free: bool,
    arm: ArmProperties = DEFAULT_ARM,
    modal_damping: float = 0.01,
    pendulum_damping: float = 0.005,
    modes: int = MODES,
) -> PlantMatrices:
    """The linearized arm with the pendulum of `length` free or locked."""
    mm = modal_model(arm, modes)
    t, h = mm.tip, mm.hub
    mb = arm.bob_mass
    m = len(t)
    Kq = np.diag(mm.frequencies**2)
    Cq = np.diag(2 * modal_damping * mm.frequencies)
    Fq = np.column_stack([h, t])
    Mq = np.eye(m) + mb * np.outer(t, t)
    if not free:
        return PlantMatrices(Mq, Cq, Kq, Fq, mm, False, mb, length)
    wp = math.sqrt(GRAVITY / length)
    M = np.zeros((m + 1, m + 1))
    M[:m, :m] = Mq
    M[:m, m] = M[m, :m] = mb * length * t
    M[m, m] = mb * length**2
    K = np.zeros_like(M)
    K[:m, :m] = Kq
    K[m, m] = mb * GRAVITY * length
    C = np.zeros_like(M)
    C[:m, :m] = Cq
    C[m, m] = 2 * pendulum_damping * mb * length**2 * wp
    F = np.vstack([Fq, np.zeros((1, 2))])
    return PlantMatrices(M, C, K, F, mm, True, mb, length)
