"""Paper A's very flexible arm: a pinned-hub Euler-Bernoulli beam by finite elements, its fit to the
measured locked-pendulum modes, and its modal truncation (plain numpy and scipy).

The beam moves in the horizontal plane. Each node has a lateral displacement w and a slope θ in the
inertial frame (small angles). The hub is pinned (w = 0 at the root) and free to rotate: the hub
angle is the root slope, loaded by the hub inertia and driven by the hub torque. The payload pad at
the tip adds its mass to the tip displacement and its rotary inertia to the tip slope; the pad's
lateral displacement is the payload position Yp, its slope the payload orientation. With the
pendulum locked, its bob moves with the pad, so the bob mass adds to the pad mass.

`fit_arm` adjusts the hub inertia, the pad mass and the pad inertia (bob mass a fixed fraction of
the pad mass) so that the first three flexible modes with the pendulum locked are 1.4, 3.4 and
8.7 Hz (paper A, section 2), with scipy.optimize.least_squares. DEFAULT_ARM holds its result.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import eigh

TARGET_HZ = (1.4, 3.4, 8.7)


@dataclass(frozen=True)
class ArmProperties:
    """Geometry and mass properties. The strip is aluminium, 1.2 m x 50 mm x 1.97 mm."""

    length: float = 1.2  # m
    bending_stiffness: float = 2.23  # EI, N.m2
    beam_mass: float = 0.32  # kg
    hub_inertia: float = 0.069  # kg.m2
    pad_mass: float = 0.334  # kg, pad alone
    pad_inertia: float = 0.0135  # kg.m2
    bob_fraction: float = 0.15  # pendulum bob mass / pad mass
    elements: int = 8

    @property
    def bob_mass(self) -> float:
        return self.bob_fraction * self.pad_mass


def assemble(p: ArmProperties, tip_mass: float) -> tuple[np.ndarray, np.ndarray, dict[str, int]]:
    """Stiffness and mass matrices of the pinned-hub beam with `tip_mass` on the tip displacement.

    Returns (K, M, index) where index maps 'hub_angle', 'tip_position', 'tip_slope' to rows.
    """
    n = p.elements
    a = p.length / n
    rho = p.beam_mass / p.length
    ke = (
        p.bending_stiffness
        / a**3
        * np.array(
            [
                [12, 6 * a, -12, 6 * a],
                [6 * a, 4 * a * a, -6 * a, 2 * a * a],
                [-12, -6 * a, 12, -6 * a],
                [6 * a, 2 * a * a, -6 * a, 4 * a * a],
            ]
        )
    )
    me = (
        rho
        * a
        / 420
        * np.array(
            [
                [156, 22 * a, 54, -13 * a],
                [22 * a, 4 * a * a, 13 * a, -3 * a * a],
                [54, 13 * a, 156, -22 * a],
                [-13 * a, -3 * a * a, -22 * a, 4 * a * a],
            ]
        )
    )
    size = 2 * (n + 1)
    K, M = np.zeros((size, size)), np.zeros((size, size))
    for e in range(n):
        s = slice(2 * e, 2 * e + 4)
        K[s, s] += ke
        M[s, s] += me
    M[1, 1] += p.hub_inertia
    M[2 * n, 2 * n] += tip_mass
    M[2 * n + 1, 2 * n + 1] += p.pad_inertia
    keep = list(range(1, size))  # the root displacement is pinned
    K, M = K[np.ix_(keep, keep)], M[np.ix_(keep, keep)]
    return K, M, {"hub_angle": 0, "tip_position": 2 * n - 1, "tip_slope": 2 * n}


def locked_frequencies(p: ArmProperties, count: int = 3) -> np.ndarray:
    """The first `count` flexible-mode frequencies (Hz) with the pendulum locked and the hub free."""
    K, M, _ = assemble(p, p.pad_mass + p.bob_mass)
    w2 = eigh(K, M, eigvals_only=True)
    return np.sqrt(np.clip(w2[1 : count + 1], 0, None)) / (2 * np.pi)  # w2[0] is the rigid-body rotation


def fit_arm(p: ArmProperties = ArmProperties(), target: tuple[float, ...] = TARGET_HZ) -> ArmProperties:
    """Hub inertia, pad mass and pad inertia that put the first flexible modes at `target`."""
    from scipy.optimize import least_squares

    def trial(x: np.ndarray) -> ArmProperties:
        return replace(
            p, hub_inertia=float(np.exp(x[0])), pad_mass=float(np.exp(x[1])), pad_inertia=float(np.exp(x[2]))
        )

    def residual(x: np.ndarray) -> np.ndarray:
        return locked_frequencies(trial(x), len(target)) / np.array(target) - 1

    x0 = np.log([p.hub_inertia, p.pad_mass, p.pad_inertia])
    fit = least_squares(residual, x0, xtol=1e-14, ftol=1e-14, gtol=1e-14)
    return trial(fit.x)


# fit_arm(ArmProperties()) gives these: hub 0.06964 kg.m2, pad 0.2819 kg (bob 0.0423 kg), pad inertia
# 0.01350 kg.m2; locked modes 1.400 / 3.400 / 8.700 Hz (tests/test_paper_a.py refits and compares).
DEFAULT_ARM = ArmProperties(
    hub_inertia=0.0696419368995101, pad_mass=0.2819133901958874, pad_inertia=0.01349611365082217
)


def scaled_arm(factors: dict[str, float], arm: ArmProperties = DEFAULT_ARM) -> ArmProperties:
    """`arm` with each named property multiplied by its factor ({'bending_stiffness': 0.95}: EI -5 %)."""
    return replace(arm, **{name: getattr(arm, name) * f for name, f in factors.items()})


@dataclass(frozen=True)
class ModalModel:
    """The beam and pad without the bob, truncated to its first `modes` modes (rigid rotation first).

    Generalized coordinates q with unit modal mass; `stiffness` holds ω² per mode; rows of `shapes`
    give the hub angle, tip position and tip slope as shapes[row] @ q.
    """

    frequencies: np.ndarray  # rad/s
    hub: np.ndarray  # hub angle per unit q
    tip: np.ndarray  # tip (payload) position per unit q
    slope: np.ndarray  # tip (payload orientation) per unit q


def modal_model(p: ArmProperties, modes: int = 6) -> ModalModel:
    K, M, idx = assemble(p, p.pad_mass)
    w2, phi = eigh(K, M)
    phi = phi[:, :modes]  # eigh returns M-orthonormal vectors
    w = np.sqrt(np.clip(w2[:modes], 0, None))
    w[0] = 0.0
    return ModalModel(w, phi[idx["hub_angle"]].copy(), phi[idx["tip_position"]].copy(), phi[idx["tip_slope"]].copy())
