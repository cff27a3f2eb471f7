"""The self-tuning regulator's model knowledge (paper A, section 4): the critical region of the
s-plane and the map from a critical pole to a pendulum length (eq. 13), both from the closed loop
of the rigid design with the free pendulum (flexfmu/control/lqg.py)."""

from __future__ import annotations

import math

import numpy as np

from .lqg import Weights, closed_loop, design
from .region import REGION_F_MAX, REGION_F_MIN, REGION_ZETA_MAX, REGION_ZETA_MIN  # noqa: F401 (re-exported)
from .roots import length_of, rigid_design_roots  # noqa: F401 (re-exported: the eq. 13 table)

PENDULUM_RANGE_HZ = (1.5, 2.5)  # sqrt(g/l) of the pendulums the experiment can set


ONSET_DAMPING = -0.15  # lowest damping of the region: see critical_region


def critical_region(
    position_weight: float = Weights().payload_position, margin_hz: float = 0.2, zeta_margin: float = 0.03
) -> tuple[float, float, float, float]:
    """(f_min, f_max, ζ_min, ζ_max): the rigid design's pendulum roots over PENDULUM_RANGE_HZ with
    margins, stopping short of the arm's closed-loop modes (the second one sits near 3.2 Hz).

    ζ_min is below zero: a window that holds the onset of a swing (the pendulum's release, an
    impulse) has quiet samples before it, which ESPRIT fits as a growing mode, at about −25 % damping
    in the first windows after a release and rising to the true value as the window fills. Down to
    ONSET_DAMPING counts as a detection, so that it comes early; the supervisor identifies the
    frequency only from steady ones."""
    roots = rigid_design_roots(position_weight)
    inside = roots[(roots[:, 0] >= PENDULUM_RANGE_HZ[0]) & (roots[:, 0] <= PENDULUM_RANGE_HZ[1])]
    locked = closed_loop(design(None, Weights(payload_position=position_weight)), None).poles()
    arm = locked[(locked.imag > 0) & (-locked.real / np.abs(locked) < 0.1)].imag / (2 * math.pi)
    f_min = inside[:, 2].min() - margin_hz
    f_max = min(inside[:, 2].max() + margin_hz, arm[arm > inside[:, 2].max()].min() - 0.15)
    return (
        round(float(f_min), 2),
        round(float(f_max), 2),
        ONSET_DAMPING,
        round(float(inside[:, 3].max() + zeta_margin), 2),
    )


def length_from_pole(
    frequency_hz: float,
    position_weight: float = Weights().payload_position,
    payload_amplitude: float = 0.0,
    slowdown: float = 0.0,
    table: np.ndarray | None = None,
) -> float:
    """Eq. 13 inverted: the pendulum length whose root has this frequency, under the rigid design (or
    under the design whose `table` is given, control.roots.dynamic_design_roots).

    A large swing runs slower than the linear closed loop, by c θ² at amplitude θ with c measured
    on the nonlinear models (`slowdown`, c: flexfmu/models/swing_calibration.py measures it under the
    rigid design, about 0.086, against 1/16 for a pendulum hanging from a fixed point). Given the
    mode's amplitude in the payload position, θ is taken from the mode's |Yp/φ| in the model and the
    observed frequency raised by that factor before the table is read."""
    roots = rigid_design_roots(position_weight) if table is None else table
    order = np.argsort(roots[:, 2])
    f, lengths, ratios = roots[order, 2], roots[order, 1], roots[order, 4]
    if payload_amplitude > 0:
        theta = min(payload_amplitude / float(np.interp(frequency_hz, f, ratios)), math.radians(60))
        frequency_hz /= 1 - slowdown * theta * theta
    return float(np.interp(frequency_hz, f, lengths))
