"""The pendulum root against the pendulum's frequency. Under the rigid design: the table eq. 13 is read
from (flexfmu/control/adaptation.py) and the linear frequencies a large swing is compared with
(flexfmu/models/swing_calibration.py), stored in the supervisor's FMU at build time
(flexfmu/precompute.py). Under a dynamic design, on a pendulum that has changed: the table a second
adaptation is read from, computed when first needed."""

from __future__ import annotations

import math

import numpy as np

from ..precompute import precomputed
from .lqg import Weights, closed_loop, design, pendulum_root


def length_of(hz: float) -> float:
    return 9.81 / (2 * math.pi * hz) ** 2


def root_table(d, frequencies: np.ndarray) -> np.ndarray:
    """(sqrt(g/l) Hz, length m, root Hz, root damping, |Yp/φ| of the root's mode) of design `d`'s
    pendulum root on plants with the pendulums of `frequencies`."""
    rows = []
    for hz in frequencies:
        L = length_of(hz)
        cl = closed_loop(d, L)
        r = pendulum_root(cl, L)
        z, v = np.linalg.eig(cl.M)
        mode = v[:, int(np.argmin(np.abs(z - np.exp(r / 60))))]
        ratio = abs(cl.payload_position @ mode) / abs(cl.pendulum_angle @ mode)
        rows.append((hz, L, r.imag / (2 * math.pi), -r.real / abs(r), ratio))
    return np.array(rows)


@precomputed
def rigid_design_roots(position_weight: float = Weights().payload_position, points: int = 41) -> np.ndarray:
    """The rigid design's pendulum root (columns as root_table), from 1.3 to 2.7 Hz: eq. 13."""
    return root_table(design(None, Weights(payload_position=position_weight)), np.linspace(1.3, 2.7, points))


def dynamic_root_table(d, points: int = 37) -> np.ndarray:
    """Dynamic design `d`'s pendulum root on plants of 1.2 to 3.0 Hz (columns as root_table): the
    table a second adaptation is read from, and the one the controller's 'robust' selection reads."""
    return root_table(d, np.linspace(1.2, 3.0, points))


@precomputed
def dynamic_design_roots(
    design_length: float, position_weight: float = Weights().payload_position, points: int = 37
) -> np.ndarray:
    """dynamic_root_table of the dynamic design for `design_length`, on plants whose pendulum is
    another. Away from its own pendulum the design leaves the root lightly damped, or growing, near
    the new pendulum's frequency, in the critical region."""
    return dynamic_root_table(design(design_length, Weights(payload_position=position_weight)), points)
