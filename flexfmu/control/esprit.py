"""ESPRIT subspace identification of the excited poles of a sampled system (paper A, Appendix C).

From a window of N samples of inputs u and outputs y (means removed):
  1. block Hankel matrices U and Y with `rows` block rows and N − rows + 1 columns;
  2. Y projected onto the orthogonal complement of U's row space, Y U⊥ (the part of the outputs that
     the inputs do not explain: the free response of the excited modes);
  3. its singular values, as many as its rank (the columns less U's rank: the exact zeros the
     projection adds would pull the noise floor to zero); the order n is the number of them above
     the noise floor (`order_by_floor`) or before the largest gap (`order_by_gap`);
  4. the first n left singular vectors span the extended observability matrix; its shift invariance
     P1 A = P2 (P without its last / first block row) is solved by total least squares for A;
  5. the eigenvalues of A, mapped to the s-plane, s = ln(z)/T.
For a closed loop, u is the commanded reference, not the hub torque: the torque depends on past
outputs through the feedback, and projecting it out would remove the free response itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def noise_std(signal: np.ndarray, differences: int = 3) -> np.ndarray:
    """Per-channel standard deviation of the white measurement noise in a (samples, channels) window.

    The k-th difference of white noise of deviation σ has deviation σ √C(2k, k) (√20 for k = 3),
    while it shrinks a mode of frequency f by (2 sin(πfT))^k, 0.018 for 2.5 Hz at 60 Hz: the RMS of
    the third differences, scaled, measures the noise and hardly the signal (a 2.5 Hz swing 50 times
    the noise adds about 1 %; over 120 samples the estimate scatters by about 9 %)."""
    dk = np.diff(np.asarray(signal, dtype=float), differences, axis=0)
    return np.sqrt(np.mean(dk * dk, axis=0) / math.comb(2 * differences, differences))


def hankel(signal: np.ndarray, rows: int) -> np.ndarray:
    """Block Hankel matrix of a (samples, channels) signal with `rows` block rows."""
    samples, channels = signal.shape
    cols = samples - rows + 1
    H = np.empty((rows * channels, cols))
    for i in range(rows):
        H[i * channels : (i + 1) * channels] = signal[i : i + cols].T
    return H


# R's diagonal within a factor 1e-6 of its largest entry: U has full row rank by a wide margin
# (the SVD's tolerance is 1e-10 on the singular values)
QR_RANK_MARGIN = 1e-6


def complement(U: np.ndarray, tolerance: float = 1e-10) -> np.ndarray:
    """Orthonormal columns spanning the orthogonal complement of U's row space, Π⊥ = N Nᵀ.

    U's numerical rank (singular values above `tolerance` times the largest) sets its dimension:
    a reference that is smooth or piecewise constant gives a Hankel matrix of low numerical rank,
    and projecting out more directions than it spans would remove arbitrary parts of the data.

    A U of full row rank (a reference step: every row a shifted step) takes a Householder QR of Uᵀ,
    half the time of its SVD: Q's columns past U's rows span the same complement. Full rank is taken
    from R's diagonal only when it is far from the SVD's tolerance (`QR_RANK_MARGIN`); a U any
    closer to rank-deficient takes the SVD, which decides the rank."""
    if U.shape[0] < U.shape[1]:
        Q, R = np.linalg.qr(U.T, mode="complete")
        d = np.abs(np.diagonal(R))
        if d.size and d.min() > QR_RANK_MARGIN * d.max():
            return Q[:, U.shape[0] :]
    W, sv, _ = np.linalg.svd(U.T, full_matrices=True)
    rank = int(np.count_nonzero(sv > tolerance * sv[0])) if sv.size and sv[0] > 0 else 0
    return W[:, rank:]


def order_by_floor(s: np.ndarray, floor_factor: float = 4.0, max_order: int = 12) -> int:
    """Singular values above `floor_factor` times the noise floor (the median of the lower half).
    `s` is in descending order, so the median is read off the middle (np.median sorts again)."""
    lower = s[len(s) // 2 :]
    m = len(lower)
    floor = 0.5 * (lower[(m - 1) // 2] + lower[m // 2]) if len(s) > 1 else 0.0
    return min(int(np.count_nonzero(s > floor_factor * floor)), max_order)


def order_by_gap(s: np.ndarray, max_order: int = 12, min_ratio: float = 3.0) -> int:
    """The order before the largest ratio of consecutive singular values (0 if no gap reaches min_ratio)."""
    top = s[: max_order + 1]
    ratios = top[:-1] / np.maximum(top[1:], 1e-300)
    k = int(np.argmax(ratios))
    return k + 1 if ratios[k] >= min_ratio else 0


def left_singular(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Left singular vectors and singular values of M (descending), from the eigenvalues of M Mᵀ.

    Half the time of an SVD for the Hankel matrices here (90 x 91), and precise enough: the
    singular values that matter lie within a few decades of the largest, and squaring them stays
    far from the rounding floor."""
    w, V = np.linalg.eigh(M @ M.T)
    k = min(M.shape)  # a wide matrix's rank: the remaining eigenvalues are zero
    return V[:, ::-1][:, :k], np.sqrt(np.maximum(w[::-1][:k], 0.0))


def projected_singular(Y: np.ndarray, N: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Left singular vectors and the singular values of Y Π⊥ = (Y N) Nᵀ: those of B = Y N, which
    has all the nonzero ones (Y Π⊥ has at most as many as N has columns), so that the noise floor
    is read from the singular values the projection leaves, not from the exact zeros it adds. From
    the smaller Gram of B: Bᵀ B is 61 x 61 for the identifier's window with a moving reference,
    against 90 x 90."""
    B = Y @ N
    if B.shape[1] >= B.shape[0]:  # the row-side Gram is the smaller one
        return left_singular(B)
    w, V = np.linalg.eigh(B.T @ B)
    w, V = w[::-1], V[:, ::-1]
    s = np.sqrt(np.maximum(w, 0.0))
    return (B @ V) / np.maximum(s, 1e-300), s


def shift_invariance(P: np.ndarray, channels: int) -> np.ndarray:
    """A from P1 A = P2 by total least squares."""
    P1, P2 = P[:-channels], P[channels:]
    n = P.shape[1]
    C = np.hstack([P1, P2])
    _, V = np.linalg.eigh(C.T @ C)  # right singular vectors of [P1 P2], ascending
    V = V[:, ::-1]
    V12, V22 = V[:n, n:], V[n:, n:]
    return -V12 @ np.linalg.inv(V22)


@dataclass
class EspritResult:
    singular_values: np.ndarray
    order: int
    poles: np.ndarray  # s-plane, one of each conjugate pair (imag >= 0)
    shares: np.ndarray | None = None  # fraction of the window's (projected) energy carried by each pole's mode
    amplitudes: np.ndarray | None = None  # each mode's amplitude in output channel 0 at the window's end

    def in_region(
        self, f_min: float, f_max: float, zeta_max: float, zeta_min: float = -1.0, min_share: float = 0.0
    ) -> np.ndarray:
        f = self.poles.imag / (2 * math.pi)
        zeta = -self.poles.real / np.maximum(np.abs(self.poles), 1e-12)
        shares = self.shares if self.shares is not None else np.ones(len(self.poles))
        keep = (f >= f_min) & (f <= f_max) & (zeta <= zeta_max) & (zeta >= zeta_min) & (shares >= min_share)
        return self.poles[keep]


def mode_shares(
    P: np.ndarray, s: np.ndarray, Vt: np.ndarray, A: np.ndarray, channels: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigenvalues of A, the share of the window's energy each mode carries, and each mode's
    amplitude in the first output channel at the window's last sample: the data's rank-n part
    P S Vᵀ split into rank-one modal parts (P t_k)(z_k), z = T⁻¹ S Vᵀ. The last sample is the last
    block row of the last column; a real oscillation is a conjugate pair, so its amplitude is twice
    the part's modulus."""
    z, T = np.linalg.eig(A)
    X = s[:, None] * Vt
    Z = np.linalg.solve(T, X)
    PT = P @ T
    energy = np.linalg.norm(PT, axis=0) ** 2 * np.linalg.norm(Z, axis=1) ** 2
    amplitude = 2 * np.abs(PT[-channels] * Z[:, -1])
    return z, energy / energy.sum(), amplitude


def esprit(
    y: np.ndarray,
    u: np.ndarray | None,
    sample_time: float,
    rows: int = 30,
    rule: str = "floor",
    floor_factor: float = 4.0,
    max_order: int = 20,
) -> EspritResult:
    """The excited poles of the window (y: samples x outputs, u: samples x inputs or None). The
    defaults are the EspritIdentifier's (for 120 samples of three outputs at 60 Hz)."""
    y = np.asarray(y, dtype=float)
    y = y - y.mean(axis=0)
    Y = hankel(y, rows)
    U = hankel(np.asarray(u, dtype=float) - np.mean(u, axis=0), rows) if u is not None and np.ptp(u) > 0 else None
    projected = U is not None and bool(np.any(U))
    N = complement(U) if U is not None and projected else None  # Y Π⊥ = (Y N) Nᵀ
    P, s = projected_singular(Y, N) if N is not None else left_singular(Y)
    # total least squares needs [P1 P2] to have at least 2n rows: P1 has rows - 1 block rows
    max_order = min(max_order, (rows - 1) * y.shape[1] // 2)
    if projected and rule == "floor":
        # Under a moving reference the order is max_order: the model over-fits and the critical
        # region and the mode shares pick the pole. The floor rule read on the singular values the
        # projection leaves gives a low order there, and a biased frequency: 1.90 Hz for the 2.0 Hz
        # pendulum dropped during a slew (adaptive_drop_slew.ssd), against 1.97 Hz over-fitted.
        n = max_order
    else:
        n = order_by_floor(s, floor_factor, max_order) if rule == "floor" else order_by_gap(s, max_order)
    if n == 0:
        return EspritResult(s, 0, np.zeros(0, dtype=complex))
    A = shift_invariance(P[:, :n], y.shape[1])
    # the first n right singular vectors of Y Π⊥, Pᵀ Y Π⊥ / s, multiplied from the left (Y Π⊥ itself,
    # 90 x 91 from 90 x 61 x 91, is never formed)
    PtY = P[:, :n].T @ Y
    Vt = ((PtY @ N) @ N.T if N is not None else PtY) / np.maximum(s[:n, None], 1e-300)
    z, share, amplitude = mode_shares(P[:, :n], s[:n], Vt, A, y.shape[1])
    keep = np.abs(z) > 1e-12
    poles = np.log(z[keep].astype(complex)) / sample_time
    share, amplitude = share[keep], amplitude[keep]
    upper = poles.imag >= 0
    # a conjugate pair's energy is split between its two members
    pair = np.where(poles.imag[upper] > 1e-9, 2.0, 1.0)
    return EspritResult(s, n, poles[upper], share[upper] * pair, amplitude[upper])
