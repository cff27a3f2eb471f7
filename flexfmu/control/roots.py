"""The rigid design's pendulum root against the pendulum's frequency: the table eq. 13 is read
from (flexfmu/control/adaptation.py) and the linear frequencies a large swing is compared with
(flexfmu/models/swing_calibration.py). Stored in the supervisor's FMU at build time (flexfmu/precompute.py)."""
from __future__ import annotations

import math

import numpy as np

from ..precompute import precomputed
from .lqg import Weights, closed_loop, design, pendulum_root


def length_of(hz: float) -> float:
    return 9.81 / (2 * math.pi * hz) ** 2


@precomputed
def rigid_design_roots(position_weight: float = Weights().payload_position, points: int = 41) -> np.ndarray:
    """(sqrt(g/l) Hz, length m, root Hz, root damping, |Yp/φ| of the root's mode) of the rigid
    design's pendulum root, from 1.3 to 2.7 Hz."""
    d = design(None, Weights(payload_position=position_weight))
    rows = []
    for hz in np.linspace(1.3, 2.7, points):
        L = length_of(hz)
        cl = closed_loop(d, L)
        r = pendulum_root(cl, L)
        z, v = np.linalg.eig(cl.M)
        mode = v[:, int(np.argmin(np.abs(z - np.exp(r / 60))))]
        ratio = abs(cl.payload_position @ mode) / abs(cl.pendulum_angle @ mode)
        rows.append((hz, L, r.imag / (2 * math.pi), -r.real / abs(r), ratio))
    return np.array(rows)
