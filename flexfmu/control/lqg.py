"""Frequency-shaped LQG designs for paper A's arm (section 3 and Appendix B), with python-control.

Sampling at T = 1/60 s. The vision system's payload position and orientation reach the controller
two samples late (a 30 ms delay: a frame taken at kT arrives at kT + 30 ms, first used at
(k+2)T); the hub rate arrives at once. The estimator's model carries those delay states.

The control weighting R(jω) rises above 5 Hz (Fig. 7): the cost weights u_f = P(s) u with the lead
P(s) = ((s/ω1 + 1)/(s/ω2 + 1))², ω1 = 2π 5 Hz, ω2 = 2π 20 Hz, realised by filter states driven by
u; the LQR of the plant augmented with them has a cross weight N (control.dlqr with N).
The controlled outputs are those of eq. 11 (payload position, orientation, orientation rate),
and for the dynamic designs of eq. 12 (adding the pendulum angle and rate); the weights start from
Bryson's rule as in Appendix B and were tuned on the closed-loop roots and step responses.
A constant-gain Kalman filter (control.dlqe) estimates the plant and delay states from the
process noise on the hub torque (and, for dynamic designs, a lateral force on the bob, without
which the filter leaves the pendulum pole lightly damped) and the sensor noise.

The dynamic designs' weights trade the pendulum's damping against the payload error the sensor
noise leaves (ClosedLoop.payload_noise_rms, the steady-state RMS by a discrete Lyapunov equation).
Sensor noise reaches the payload through the pendulum feedback: the noisy pendulum-rate estimate
becomes torque noise, which the arm's rigid body integrates into a slow wander that a soft position
loop lets grow. The dynamic designs therefore have a stiff position loop (0.015 m), weigh the hub
rate as 10 mrad/s and the bob's force as 0.015 N, and see the reference through a critically damped
prefilter at 0.27 Hz, so that their step still rises in 2 s as the paper's. Their estimators weigh
the vision orientation as 20 mrad, four times the sensor's noise, which keeps most of that noise
out of the payload. The short pendulums are the least damped, so from 2.0 to 2.5 Hz the bob force
noise rises from 0.015 to 0.025 N (`Weights.bob_force_noise_for`). What these choices give (noise
RMS, pendulum damping, robustness to an arm off the model): `flexfmu report paper-a-lqg` and
docs/paper_a.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ..physics.flexible_arm import ArmProperties
    from ..physics.linear_plant import PlantMatrices

# python-control, scipy.linalg and the plant model (flexfmu/physics) are imported where a design is
# computed, not here: a controller FMU reads its stored designs (flexfmu/precompute.py) through this
# module's classes, and starts without them.

SAMPLE_TIME = 1 / 60
VISION_DELAY_SAMPLES = 2


@dataclass(frozen=True)
class Weights:
    """Bryson-style weights: the largest acceptable value of each controlled output, and so on."""

    payload_position: float = 0.15  # m (the rigid design)
    dynamic_payload_position: float = 0.015  # m (the dynamic designs: a stiff loop, see the module)
    payload_orientation: float = 0.6  # rad
    orientation_rate: float = 0.15  # rad/s
    pendulum_angle: float = 0.2  # rad (dynamic designs)
    pendulum_rate: float = 0.7  # rad/s (dynamic designs)
    reference_filter_hz: float = 0.27  # natural frequency of the dynamic designs' reference prefilter
    torque: float = 0.5  # N.m, the weight of the shaped control
    shaping_corner_hz: float = 5.0
    shaping_roll_hz: float = 20.0
    torque_noise: float = 0.05  # N.m, process noise
    bob_force_noise: float = 0.015  # N, process noise on the bob, of dynamic designs (long pendulums)
    short_bob_force_noise: float = 0.025  # N, the same from schedule_hz[1]
    # sqrt(g/l) (Hz) between which the bob force noise goes linearly from the long to the short value
    schedule_hz: tuple[float, float] = (2.0, 2.5)
    position_noise: float = 0.001  # m, vision
    orientation_noise: float = 0.005  # rad, vision
    rate_noise: float = 0.002  # rad/s, hub rate sensor (the rigid design)
    dynamic_rate_noise: float = 0.01  # rad/s, hub rate sensor as the dynamic designs weigh it
    dynamic_orientation_noise: float = 0.02  # rad, vision orientation as the dynamic designs weigh it
    model_vision_delay: bool = True  # the estimator carries the 30 ms delay; False: the paper's, without

    def bob_force_noise_for(self, length: float) -> float:
        """The bob force noise of the dynamic design for a pendulum of `length`: the long pendulums'
        up to schedule_hz[0], the short ones' from schedule_hz[1], linear between."""
        from ..physics.linear_plant import GRAVITY

        low, high = self.schedule_hz
        hz = math.sqrt(GRAVITY / length) / (2 * math.pi)
        x = min(max((hz - low) / (high - low), 0.0), 1.0) if high > low else float(hz >= high)
        return self.bob_force_noise + x * (self.short_bob_force_noise - self.bob_force_noise)


@dataclass
class Design:
    """One controller of the bank: estimator and regulator matrices, and what they were built for."""

    length: float | None  # pendulum length of the model, None for the rigid design
    Ad: np.ndarray  # estimator model: plant and delay states
    Bd: np.ndarray
    Cm: np.ndarray  # measured outputs [position, orientation, hub rate] of the estimator state
    L: np.ndarray  # Kalman gain of the measurement update (current estimator)
    K: np.ndarray  # regulator gain on [plant states, filter states]
    Af: np.ndarray  # shaping filter
    Bf: np.ndarray
    n_plant: int  # plant states (modal coordinates and rates)
    reference: np.ndarray  # plant state per metre of commanded payload position
    coordinates: list[str] = field(default_factory=list)  # names of the plant states, to map designs
    # reference prefilter x_r[k+1] = Ar x_r + Br r, r_f = Cr x_r (dynamic designs; none: 0 states, r_f = r)
    Ar: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    Br: np.ndarray = field(default_factory=lambda: np.zeros((0, 1)))
    Cr: np.ndarray = field(default_factory=lambda: np.zeros((1, 0)))
    # the Kalman filter's noise model and stationary prediction covariance (for a time-varying start)
    W: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # process noise covariance, G Qn G'
    V: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # measurement noise covariance, Rn
    P: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    def settled_reference(self, r: float) -> np.ndarray:
        """The prefilter's state at rest on the reference r (its output is then r)."""
        n = self.Ar.shape[0]
        return np.linalg.solve(np.eye(n) - self.Ar, self.Br[:, 0] * r) if n else np.zeros(0)

    @property
    def n_estimator(self) -> int:
        return self.Ad.shape[0]


def _plant_matrices(length: float, free: bool, arm: ArmProperties | None = None) -> PlantMatrices:
    from ..physics.linear_plant import plant_matrices

    return plant_matrices(length, free) if arm is None else plant_matrices(length, free, arm=arm)


def _c2d(A: np.ndarray, B: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    n, m = B.shape
    Z = np.zeros((n + m, n + m))
    Z[:n, :n], Z[:n, n:] = A, B
    from scipy.linalg import expm

    E = expm(Z * T)
    return E[:n, :n], E[:n, n:]


def shaping_filter(w: Weights, T: float = SAMPLE_TIME) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Discrete realisation (Af, Bf, Cf, Df) of P(s) = ((s/ω1 + 1)/(s/ω2 + 1))²."""
    import control

    w1, w2 = 2 * math.pi * w.shaping_corner_hz, 2 * math.pi * w.shaping_roll_hz
    lead = control.tf([1 / w1, 1], [1 / w2, 1])
    P = control.ss(lead * lead)
    Pd = control.c2d(P, T, method="tustin")
    return np.asarray(Pd.A), np.asarray(Pd.B), np.asarray(Pd.C), np.asarray(Pd.D)


def _filter_riccati(A: np.ndarray, C: np.ndarray, W: np.ndarray, V: np.ndarray) -> np.ndarray:
    """Prediction covariance P of the stationary Kalman filter for x' = A x + w, y = C x + v.

    scipy's solver first; its QZ reordering fails for some plants (the delay line's zero eigenvalues
    and the rigid mode's unit one), and then the Riccati recursion is iterated to its fixed point.
    """
    from scipy.linalg import solve_discrete_are

    for balanced in (True, False):
        try:
            return solve_discrete_are(A.T, C.T, W, V, balanced=balanced)
        except (ValueError, np.linalg.LinAlgError):
            pass
    P = W.copy()
    for _ in range(200_000):
        S = C @ P @ C.T + V
        nxt = A @ (P - P @ C.T @ np.linalg.solve(S, C @ P)) @ A.T + W
        nxt = (nxt + nxt.T) / 2
        if np.max(np.abs(nxt - P)) <= 1e-13 * max(1.0, np.max(np.abs(P))):
            return nxt
        P = nxt
    raise ValueError("the Kalman filter's Riccati equation did not converge")


def estimator_model(
    plant: PlantMatrices, T: float = SAMPLE_TIME, vision_delay: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(Ae, Be, G, Cm) of the sampled plant as a Kalman filter sees it: x[k+1] = Ae x[k] + Be u[k] +
    G w[k], measured [payload position, orientation, hub rate] = Cm x[k]. With `vision_delay` the
    state carries two samples of the vision outputs (the 30 ms delay). G's columns: the hub torque,
    and for a free pendulum a lateral force on the bob (the pendulum itself is disturbed)."""
    A, B = plant.first_order()
    Cy, names = plant.outputs()
    row = {name: Cy[i] for i, name in enumerate(names)}
    n = A.shape[0]
    Ad, Bd = _c2d(A, B, T)
    bu = Bd[:, :1]
    nd = 2 * VISION_DELAY_SAMPLES if vision_delay else 0
    Cv = np.array([row["payload_position"], row["payload_orientation"]])
    Ae = np.zeros((n + nd, n + nd))
    Ae[:n, :n] = Ad
    if nd:
        Ae[n : n + 2, :n] = Cv
        Ae[n + 2 : n + 4, n : n + 2] = np.eye(2)
    Be = np.vstack([bu, np.zeros((nd, 1))])
    if plant.free:
        _, bb = _c2d(A, plant.bob_force()[:, None], T)
        G = np.vstack([np.column_stack([bu, bb]), np.zeros((nd, 2))])
    else:
        G = np.vstack([bu, np.zeros((nd, 1))])
    Cm = np.zeros((3, n + nd))
    if nd:
        Cm[0:2, n + 2 : n + 4] = np.eye(2)
    else:
        Cm[0:2, :n] = Cv
    Cm[2, :n] = row["hub_rate"]
    return Ae, Be, G, Cm


def design(length: float | None, w: Weights = Weights(), T: float = SAMPLE_TIME) -> Design:
    """The rigid design (length None: pendulum locked) or the dynamic design for a pendulum of `length`."""
    free = length is not None
    plant = _plant_matrices(length if length is not None else 0.07, free)
    Cy, names = plant.outputs()
    row = {n: Cy[i] for i, n in enumerate(names)}
    n = Cy.shape[1]
    # estimator: plant + two samples of vision delay (or, as the paper's, the plant alone: the frequency
    # shaping above 5 Hz is what then tolerates the delay); its first n states are the sampled plant
    Ae, Be, G, Cm = estimator_model(plant, T, w.model_vision_delay)
    Ad, bu = Ae[:n, :n], Be[:n]

    Af, Bf, K = _regulator(plant, row, Ad, bu, w, free, T)
    m = len(plant.modal.tip)
    L, GQG, Rn, P = _current_estimator(Ae, Cm, G, w, length)
    reference = np.zeros(n)
    reference[0] = 1 / plant.modal.tip[0]  # the rigid rotation that puts the payload 1 m over
    coordinates = [f"q{i}" for i in range(m)] + (["phi"] if free else [])
    coordinates += [f"d{c}" for c in coordinates]
    Ar, Br, Cr = reference_filter(w.reference_filter_hz if free else 0.0, T)
    return Design(
        length,
        Ae,
        Be,
        Cm,
        np.asarray(L),
        np.asarray(K),
        Af,
        Bf,
        n,
        reference,
        coordinates,
        Ar,
        Br,
        Cr,
        GQG,
        Rn,
        np.asarray(P),
    )


def _regulator(
    plant: Any, row: dict, Ad: np.ndarray, bu: np.ndarray, w: Weights, free: bool, T: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The shaping filter (Af, Bf) and the gain K of the regulator: plant + shaping filter,
    cross-weighted (eq. 5 in the time domain)."""
    import control

    n = Ad.shape[0]
    Af, Bf, Cf, Df = shaping_filter(w, T)
    nf = Af.shape[0]
    rate_row = np.zeros(n)
    m = len(plant.modal.tip)
    rate_row[n // 2 : n // 2 + m] = plant.modal.slope  # payload orientation rate
    controlled = [row["payload_position"], row["payload_orientation"], rate_row]
    scales = [w.dynamic_payload_position if free else w.payload_position, w.payload_orientation, w.orientation_rate]
    if free:
        controlled += [row["pendulum_angle"], row["pendulum_rate"]]
        scales += [w.pendulum_angle, w.pendulum_rate]
    Cc = np.array(controlled)
    Q = np.diag([1 / s**2 for s in scales])
    r = 1 / w.torque**2
    AX = np.block([[Ad, np.zeros((n, nf))], [np.zeros((nf, n)), Af]])
    BX = np.vstack([bu, Bf])
    QX = np.block([[Cc.T @ Q @ Cc, np.zeros((n, nf))], [np.zeros((nf, n)), r * Cf.T @ Cf]])
    RX = r * Df.T @ Df
    NX = np.vstack([np.zeros((n, 1)), r * Cf.T @ Df])
    K, _, _ = control.dlqr(AX, BX, (QX + QX.T) / 2, RX, NX)
    return Af, Bf, K


def _current_estimator(
    Ae: np.ndarray, Cm: np.ndarray, G: np.ndarray, w: Weights, length: float | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(L, G Qn G', Rn, P) of the current estimator, which updates the prediction with the
    measurement so that u[k] uses y[k]: the gain P C' (C P C' + R)^-1, with P the prediction
    covariance of the filter's Riccati equation. (control.dlqe returns the predictor's gain
    A P C' (...)^-1 and rejects G Qn G' when rounding leaves it a hair from symmetric, so the
    equation is solved here with scipy.)"""
    free = length is not None
    Qn = np.diag([w.torque_noise**2] + ([w.bob_force_noise_for(length) ** 2] if length is not None else []))
    Rn = np.diag(
        [
            w.position_noise**2,
            (w.dynamic_orientation_noise if free else w.orientation_noise) ** 2,
            (w.dynamic_rate_noise if free else w.rate_noise) ** 2,
        ]
    )
    GQG = G @ Qn @ G.T
    P = _filter_riccati(Ae, Cm, (GQG + GQG.T) / 2, Rn)
    L = P @ Cm.T @ np.linalg.inv(Cm @ P @ Cm.T + Rn)
    return L, (GQG + GQG.T) / 2, Rn, P


def reference_filter(natural_hz: float, T: float = SAMPLE_TIME) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Discrete (Ar, Br, Cr) of the critically damped ωn² / (s + ωn)², zero-order hold (strictly proper,
    unit DC gain); no states when `natural_hz` is 0."""
    if not natural_hz > 0:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0))
    wn = 2 * math.pi * natural_hz
    A = np.array([[0.0, 1.0], [-wn * wn, -2 * wn]])
    Ar, Br = _c2d(A, np.array([[0.0], [wn * wn]]), T)
    return Ar, Br, np.array([[1.0, 0.0]])


@dataclass
class ClosedLoop:
    """z[k+1] = M z[k] + b r of design and plant, with z = [plant, delay line, estimate, filter, prefilter]."""

    M: np.ndarray
    b: np.ndarray
    payload_position: np.ndarray  # row of z
    torque: np.ndarray  # u[k] = torque @ z[k] + torque_ref * r
    torque_ref: float
    pendulum_angle: np.ndarray | None

    def poles(self, T: float = SAMPLE_TIME) -> np.ndarray:
        """Continuous-time equivalents s = ln(z)/T of the closed-loop poles."""
        z = np.linalg.eigvals(self.M)
        z = z[np.abs(z) > 1e-9]
        return np.log(z.astype(complex)) / T

    def _estimate_start(self, d: Design) -> int:
        """Index in z of the estimate: z = [plant, delay line, estimate, shaping filter, prefilter]."""
        return self.M.shape[0] - d.n_estimator - d.Af.shape[0] - d.Ar.shape[0]

    def payload_noise_rms(self, d: Design, noise: np.ndarray) -> np.ndarray:
        """Steady-state RMS payload position (m) from white noise of standard deviations `noise` on
        each measurement (position, orientation, hub rate), one sensor at a time: the noise enters the
        estimate through the Kalman gain, and X = M X M' + G G' gives its covariance."""
        return self._noise_rms(d, noise, self.payload_position)

    def pendulum_noise_rms(self, d: Design, noise: np.ndarray) -> np.ndarray:
        """The same for the pendulum angle (rad), with the pendulum free."""
        if self.pendulum_angle is None:
            raise ValueError("the plant of this closed loop has the pendulum locked")
        return self._noise_rms(d, noise, self.pendulum_angle)

    def _noise_rms(self, d: Design, noise: np.ndarray, row: np.ndarray) -> np.ndarray:
        from scipy.linalg import solve_discrete_lyapunov

        ie = self._estimate_start(d)
        out = []
        for i, sigma in enumerate(noise):
            G = np.zeros((self.M.shape[0], 1))
            G[ie : ie + d.n_estimator, 0] = d.L[:, i] * sigma
            X = solve_discrete_lyapunov(self.M, G @ G.T)
            out.append(math.sqrt(max(float(row @ X @ row), 0.0)))
        return np.array(out)

    def step(self, r: float, steps: int) -> tuple[np.ndarray, np.ndarray]:
        """Payload position and torque after a step of the reference to r at k = 0."""
        z = np.zeros(self.M.shape[0])
        y, u = np.empty(steps), np.empty(steps)
        for k in range(steps):
            y[k] = self.payload_position @ z
            u[k] = self.torque @ z + self.torque_ref * r
            z = self.M @ z + self.b * r
        return y, u


def _measured_next(
    plant_rows: np.ndarray, plant_b: np.ndarray, Cv: np.ndarray, hub_rate: np.ndarray, D: int, at: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """(Y, yb): the measurement at k+1 as Y z[k] + yb r, from the closed loop's state z[k] (vision:
    Cv x[k + 1 - D], from the delay line at `at[1]` or the plant at `at[0]`; the hub rate: now), for
    the current estimator's update. `plant_rows` and `plant_b` are the loop's rows of the plant."""
    (ix, id1), size, n = at, plant_rows.shape[1], Cv.shape[1]
    Y = np.zeros((3, size))
    yb = np.zeros(3)
    if D >= 2:
        Y[0:2, id1 + 2 * (D - 2) : id1 + 2 * (D - 1)] = np.eye(2)
    elif D == 1:
        Y[0:2, ix : ix + n] = Cv
    else:
        Y[0:2] = Cv @ plant_rows
        yb[0:2] = Cv @ plant_b
    Y[2] = hub_rate @ plant_rows
    yb[2] = hub_rate @ plant_b
    return Y, yb


def closed_loop(
    d: Design,
    plant_length: float | None,
    T: float = SAMPLE_TIME,
    vision_delay_samples: int = VISION_DELAY_SAMPLES,
    arm: ArmProperties | None = None,
) -> ClosedLoop:
    """Design `d` controlling the plant with the pendulum of `plant_length` (None: locked), delays included:
    the vision measurement used at sample k was taken at k − `vision_delay_samples` (2: the 30 ms delay).
    `arm`: the plant's arm where it differs from the design model's (flexfmu/physics/flexible_arm.py)."""
    free = plant_length is not None
    plant = _plant_matrices(plant_length if plant_length is not None else 0.07, free, arm)
    A, B = plant.first_order()
    Cy, names = plant.outputs()
    row = {n: Cy[i] for i, n in enumerate(names)}
    Ap, Bp = _c2d(A, B[:, :1], T)
    n = Ap.shape[0]
    Cv = np.array([row["payload_position"], row["payload_orientation"]])
    ne, nf, nr = d.n_estimator, d.Af.shape[0], d.Ar.shape[0]
    Kx, Kf = d.K[0, : d.n_plant], d.K[0, d.n_plant :]
    D = int(vision_delay_samples)
    if D < 0:
        raise ValueError(f"vision_delay_samples = {D}: give 0 or more")
    nb = max(D - 1, 0)  # blocks of [position, orientation] a sample, two, ... old
    size = n + 2 * nb + ne + nf + nr
    ix, id1, ie = 0, n, n + 2 * nb
    iff, ir = ie + ne, ie + ne + nf
    sel = np.zeros(size)  # u[k] = sel @ z[k] + ref * r
    sel[ie : ie + d.n_plant] = -Kx
    sel[iff : iff + nf] = -Kf
    ref = float(Kx @ d.reference)
    if nr:  # the reference reaches the regulator through the prefilter
        sel[ir : ir + nr] = ref * d.Cr[0]
        ref = 0.0
    M = np.zeros((size, size))
    b = np.zeros(size)
    M[ix : ix + n, ix : ix + n] = Ap
    M[ix : ix + n] += np.outer(Bp[:, 0], sel)
    b[ix : ix + n] += Bp[:, 0] * ref
    for j in range(nb):  # block j holds Cv x[k - 1 - j]
        if j == 0:
            M[id1 : id1 + 2, ix : ix + n] = Cv
        else:
            M[id1 + 2 * j : id1 + 2 * j + 2, id1 + 2 * j - 2 : id1 + 2 * j] = np.eye(2)
    Y, yb = _measured_next(M[ix : ix + n], b[ix : ix + n], Cv, row["hub_rate"], D, (ix, id1))
    IL = np.eye(ne) - d.L @ d.Cm
    pred = np.zeros((ne, size))
    pred[:, ie : ie + ne] = d.Ad
    pred += np.outer(d.Bd[:, 0], sel)
    M[ie : ie + ne] = IL @ pred + d.L @ Y
    b[ie : ie + ne] = IL @ (d.Bd[:, 0] * ref) + d.L @ yb
    M[iff : iff + nf, iff : iff + nf] = d.Af
    M[iff : iff + nf] += np.outer(d.Bf[:, 0], sel)
    b[iff : iff + nf] = d.Bf[:, 0] * ref
    if nr:
        M[ir : ir + nr, ir : ir + nr] = d.Ar
        b[ir : ir + nr] = d.Br[:, 0]
    out = _plant_row(size, row["payload_position"])
    phi = _plant_row(size, row["pendulum_angle"]) if free else None
    return ClosedLoop(M, b, out, sel, ref, phi)


def _plant_row(size: int, row: np.ndarray) -> np.ndarray:
    """A row of the closed loop's state that reads the plant's `row` (the plant comes first)."""
    z = np.zeros(size)
    z[: row.size] = row
    return z


def delay_range(d: Design, plant_length: float | None, most: int = 12) -> tuple[int, int] | None:
    """The vision delays, in samples of 1/60 s, from the shortest to the longest, over which design `d`
    holds the plant stable without a break through the nominal 2 samples (the 30 ms delay); None if it
    is unstable at the nominal delay."""

    def stable(k: int) -> bool:
        return bool(np.max(closed_loop(d, plant_length, vision_delay_samples=k).poles().real) < 0)

    if not stable(VISION_DELAY_SAMPLES):
        return None
    low = VISION_DELAY_SAMPLES
    while low > 0 and stable(low - 1):
        low -= 1
    high = VISION_DELAY_SAMPLES
    while high < most and stable(high + 1):
        high += 1
    return low, high


def closed_loop_poles(d: Design, plant_length: float | None, T: float = SAMPLE_TIME) -> np.ndarray:
    return closed_loop(d, plant_length, T).poles(T)


def open_loop_pendulum_hz(length: float) -> float:
    """Frequency (Hz) of the free plant's pendulum mode: the coupled pendulum frequency, 5-9 % above
    sqrt(g/l)/2π because the pivot moves. It is the free plant's mode that the locked plant lacks."""

    def hz(free: bool) -> np.ndarray:
        A, _ = _plant_matrices(length, free).first_order()
        w = np.linalg.eigvals(A)
        return np.sort(w.imag[w.imag > 1e-6]) / (2 * math.pi)

    free, locked = hz(True), hz(False)
    gap = [np.min(np.abs(locked - f)) / f for f in free]
    return float(free[int(np.argmax(gap))])


def pendulum_root(cl: ClosedLoop, length: float, T: float = SAMPLE_TIME) -> complex:
    """The pendulum-dominated closed-loop pole (continuous-time equivalent): among the poles within a
    factor 1.6 of the open-loop pendulum frequency, the one whose mode moves the true pendulum angle
    most per unit of mode."""
    if cl.pendulum_angle is None:
        raise ValueError("the plant of this closed loop has no free pendulum")
    f0 = open_loop_pendulum_hz(length)
    z, v = np.linalg.eig(cl.M)
    nonzero = np.abs(z) > 1e-9  # the delay line contributes poles at z = 0
    z, v = z[nonzero], v[:, nonzero]
    s = np.log(z.astype(complex)) / T
    f = s.imag / (2 * math.pi)
    keep = (f > f0 / 1.6) & (f < f0 * 1.6)
    share = np.abs(cl.pendulum_angle @ v) / np.linalg.norm(v, axis=0)
    return complex(s[int(np.argmax(np.where(keep, share, -1.0)))])


def step_metrics(time: np.ndarray, y: np.ndarray, final: float) -> dict[str, float]:
    """Overshoot (%) and 10-90 % rise time (s) of a step response towards `final`."""
    rise = time[np.argmax(y >= 0.9 * final)] - time[np.argmax(y >= 0.1 * final)]
    return {"overshoot_percent": float(100 * max(0.0, (np.max(y) - final) / final)), "rise_time": float(rise)}
