"""A bank of Kalman filters over pendulum lengths: the pendulum identified by its prediction error
from the moment it is let go (flexfmu/models/filter_bank_supervisor.py runs it).

Each candidate is the linearised arm (flexfmu/physics) with a free pendulum of one frequency
sqrt(g/l) of `CANDIDATE_HZ`, sampled at 1/60 s with the 30 ms vision delay, driven by the hub torque
the controller commands (known: measured, not estimated), measured as the controller measures it
(payload position and orientation from vision, hub rate). From the let-go each candidate runs a
time-varying Kalman filter whose initial state is unknown (`initial_spread` on every state: the
pendulum's release angle, and the arm's state if it was moving), so that its summed innovation cost
Σ eᵀS⁻¹e + ln det S is the negative log-likelihood of the data under that candidate: the least one,
refined between the grid's points, is the prediction-error estimate.

The process noise is small (`torque_noise` 0.5 mN.m on the hub, `bob_noise` 2 mN on the bob): the
candidates must not follow the data by forgetting their model. The filters' gains depend only on the
candidate and the time since the let-go, so they are computed once (`gains`), not while running.

Unlike ESPRIT (flexfmu/control/esprit.py) the bank needs the let-go instant and the hub torque; in
return it identifies from the first samples after the release, as a linear model of the whole arm,
where ESPRIT's 2 s windows hold the quiet samples before it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..precompute import precomputed
from .lqg import SAMPLE_TIME, Weights

CANDIDATE_HZ = tuple(round(1.2 + 0.025 * k, 4) for k in range(65))  # 1.2 to 2.8 Hz
AMPLITUDE_WINDOW = 0.5  # s: a swing's amplitude is its pendulum-angle estimate's largest over this long


@dataclass
class Bank:
    """The candidates' sampled models, ready for `gains` and for running."""

    frequencies: np.ndarray  # (K,) sqrt(g/l)/2π of each candidate, Hz, ascending and evenly spaced
    Ae: np.ndarray  # (K, n, n)
    Be: np.ndarray  # (K, n) hub torque input
    Cm: np.ndarray  # (3, n) measured outputs, the same for every candidate
    W: np.ndarray  # (K, n, n) process noise covariance
    R: np.ndarray  # (3, 3) sensor noise covariance
    P0: np.ndarray  # (n, n) initial state covariance at the let-go
    pendulum_angle: np.ndarray  # (n,) row of the pendulum angle in the state
    gravity: float  # m/s², of the model: a frequency's length is gravity / (2π f)²


def _bank_of(
    frequencies: list[float],
    lengths: list[float],
    free: bool,
    process_noise: list[float],
    sensor_noise: list[float],
    initial_spread: float,
) -> Bank:
    """A Bank of the arm with the pendulum of each length free (or locked), with the given process
    noise (hub torque, and on the bob when free) and sensor noise, standard deviations."""
    from ..physics.linear_plant import GRAVITY, plant_matrices
    from .lqg import estimator_model

    Ae, Be, W = [], [], []
    for length in lengths:
        plant = plant_matrices(length, free)
        A, B, G, Cm = estimator_model(plant, SAMPLE_TIME, True)
        GQG = G @ np.diag(np.square(process_noise)) @ G.T
        Ae.append(A)
        Be.append(B[:, 0])
        W.append((GQG + GQG.T) / 2)
    n = Ae[0].shape[0]
    angle = np.zeros(n)
    if free:
        Cy, names = plant.outputs()
        angle[: Cy.shape[1]] = Cy[names.index("pendulum_angle")]
    return Bank(
        np.array(frequencies, dtype=float),
        np.array(Ae),
        np.array(Be),
        Cm,
        np.array(W),
        np.diag(np.square(sensor_noise)),
        np.eye(n) * initial_spread**2,
        angle,
        GRAVITY,
    )


@precomputed
def bank(
    torque_noise: float = 0.0005,
    bob_noise: float = 0.002,
    position_noise: float = Weights().position_noise,
    orientation_noise: float = Weights().orientation_noise,
    rate_noise: float = Weights().rate_noise,
    initial_spread: float = 10.0,
) -> Bank:
    """The candidates of CANDIDATE_HZ with the given process and sensor noise (standard deviations)."""
    from ..physics.linear_plant import GRAVITY

    return _bank_of(
        list(CANDIDATE_HZ),
        [GRAVITY / (2 * math.pi * hz) ** 2 for hz in CANDIDATE_HZ],
        True,
        [torque_noise, bob_noise],
        [position_noise, orientation_noise, rate_noise],
        initial_spread,
    )


@precomputed
def locked_bank(
    torque_noise: float = 0.0005,
    position_noise: float = Weights().position_noise,
    orientation_noise: float = Weights().orientation_noise,
    rate_noise: float = Weights().rate_noise,
    initial_spread: float = 10.0,
) -> Bank:
    """The one model a swing is weighed against: the arm with the pendulum locked (the bob's mass on
    the pad, as the rigid design sees it), the same noise and the same unknown initial state. Its
    `frequencies` is [NaN]."""
    return _bank_of(
        [math.nan], [0.07], False, [torque_noise], [position_noise, orientation_noise, rate_noise], initial_spread
    )


@dataclass
class OnsetDetector:
    """A change in the arm's dynamics from what the locked pendulum explains: the steady-state Kalman
    filter of the locked arm (`locked_bank`'s model, 5 mN.m of torque noise), driven by the commanded
    torque, and a CUSUM of its normalised innovation eᵀS⁻¹e (3 on average without a change) less
    `drift`. It alarms when the sum passes `threshold`; the change began where the sum last left 0."""

    Ae: np.ndarray
    Be: np.ndarray
    Cm: np.ndarray
    gain: np.ndarray
    s_inv: np.ndarray
    drift: float = 10.0
    threshold: float = 30.0

    def __post_init__(self) -> None:
        self.x = np.zeros(self.Ae.shape[0])
        self.sum = 0.0
        self.since_zero = 0  # samples since the sum was last 0

    def restart(self, x: np.ndarray) -> None:
        """Go on from the state estimate `x` (an identification's locked-arm filter), the sum at 0."""
        self.x = np.array(x, dtype=float)
        self.sum, self.since_zero = 0.0, 0

    def update(self, measured: np.ndarray, hub_torque: float) -> int | None:
        """One sample; on an alarm, how many samples ago the change began (and the sum starts again)."""
        e = measured - self.Cm @ self.x
        self.x = self.Ae @ (self.x + self.gain @ e) + self.Be * hub_torque
        self.sum = max(0.0, self.sum + float(e @ self.s_inv @ e) - self.drift)
        self.since_zero = 0 if self.sum == 0.0 else self.since_zero + 1
        if self.sum > self.threshold:
            back, self.sum, self.since_zero = self.since_zero, 0.0, 0
            return back
        return None


@precomputed
def onset_filter(torque_noise: float = 0.005) -> tuple[np.ndarray, np.ndarray]:
    """The steady-state gain and inverse innovation covariance of OnsetDetector's locked-arm filter."""
    from .lqg import _filter_riccati

    b = locked_bank(torque_noise)
    P = _filter_riccati(b.Ae[0], b.Cm, b.W[0], b.R)
    S = b.Cm @ P @ b.Cm.T + b.R
    return P @ b.Cm.T @ np.linalg.inv(S), np.linalg.inv(S)


def onset_detector(drift: float = 10.0, threshold: float = 30.0) -> OnsetDetector:
    b = locked_bank()
    gain, s_inv = onset_filter()
    return OnsetDetector(b.Ae[0], b.Be[0], b.Cm, gain, s_inv, drift, threshold)


def gains(b: Bank, steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every candidate's Kalman gain (K, steps, n, 3), inverse innovation covariance (K, steps, 3, 3)
    and ln det of it (K, steps) for the first `steps` samples from the let-go, all candidates at
    once (numpy only: tens of milliseconds for 1.5 s)."""
    K = len(b.frequencies)
    n = b.Ae.shape[1]
    C = b.Cm
    P = np.broadcast_to(b.P0, (K, n, n)).copy()
    gain = np.empty((K, steps, n, 3))
    s_inv = np.empty((K, steps, 3, 3))
    log_det = np.empty((K, steps))
    for k in range(steps):
        PC = P @ C.T  # (K, n, 3)
        S = C @ PC + b.R  # (K, 3, 3)
        Si = np.linalg.inv(S)
        G = PC @ Si
        gain[:, k], s_inv[:, k] = G, Si
        log_det[:, k] = np.linalg.slogdet(S)[1]
        P = P - G @ PC.transpose(0, 2, 1)  # (I - G C) P
        P = b.Ae @ P @ b.Ae.transpose(0, 2, 1) + b.W
        P = (P + P.transpose(0, 2, 1)) / 2
    return gain, s_inv, log_det


def least_cost_frequency(frequencies: np.ndarray, cost: np.ndarray) -> tuple[float, int]:
    """The frequency of least cost, refined by the parabola through the least grid point and its
    neighbours, and that grid point's index; NaN if the least cost lies on the grid's edge (the
    pendulum is outside the bank)."""
    j = int(np.argmin(cost))
    if j == 0 or j == len(cost) - 1:
        return math.nan, j
    a, b, c = cost[j - 1], cost[j], cost[j + 1]
    curvature = a - 2 * b + c
    offset = 0.5 * (a - c) / curvature if curvature > 0 else 0.0
    return float(frequencies[j] + offset * (frequencies[1] - frequencies[0])), j


class Identification:
    """One identification from a let-go: every candidate's filter run sample by sample, `steps`
    samples (the decision), with the largest pendulum-angle estimate over the last `amplitude_samples`."""

    def __init__(
        self,
        b: Bank,
        steps: int,
        amplitude_samples: int,
        tables: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ):
        self.bank = b
        self.gain, self.s_inv, self.log_det = tables if tables is not None else gains(b, steps)
        if self.gain.shape[1] < steps:
            raise ValueError(f"the gain tables hold {self.gain.shape[1]} samples, not {steps}")
        self.steps = steps
        self.x = np.zeros((len(b.frequencies), b.Ae.shape[1]))
        self.cost = np.zeros(len(b.frequencies))
        self.angles = np.zeros((max(1, amplitude_samples), len(b.frequencies)))
        self.k = 0

    @property
    def done(self) -> bool:
        return self.k >= self.steps

    def update(self, measured: np.ndarray, hub_torque: float) -> None:
        """One sample: each candidate's innovation and its cost, the measurement update, the prediction."""
        b, k = self.bank, self.k
        e = measured - self.x @ b.Cm.T
        self.cost += np.einsum("ki,kij,kj->k", e, self.s_inv[:, k], e) + self.log_det[:, k]
        x = self.x + np.einsum("kij,kj->ki", self.gain[:, k], e)
        self.angles[k % len(self.angles)] = x @ b.pendulum_angle
        self.x = np.einsum("kij,kj->ki", b.Ae, x) + b.Be * hub_torque
        self.k = k + 1

    def result(self) -> tuple[float, float]:
        """(the least-cost swing frequency, NaN off the bank's edge; the best candidate's swing amplitude)."""
        swing, j = least_cost_frequency(self.bank.frequencies, self.cost)
        return swing, float(np.max(np.abs(self.angles[:, j])))
