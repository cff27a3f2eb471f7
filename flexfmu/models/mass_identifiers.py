"""On-line identifiers of the tip mass of paper B, from the motor angle θm and coupling torque Γ.

Both estimate the tip angle as θt = θm − Γ/c (eq. 3), independent of the mass, and both have
direct feedthrough: the estimate read at a sample instant already includes that sample.

AlgebraicMassIdentifier (section 3): the time-varying filters of eq. 10, with time τ counted from
the last reset, give q, β, ξ, η with q = m (l² β + g l ξ) + ν η (eq. 8), free of derivatives and
initial conditions. The integrals are taken by the trapezoidal rule at the sample time. With
φ = [l² β + g l ξ, η], A[k] = A[k−1] + φφᵀ Ts and B[k] = B[k−1] + φ q Ts (eq. 15) give
[m, ν] = A⁻¹ B (eq. 16). While A is singular (the first samples) the estimate is held; while only
m is identifiable (the arm at rest: β = η = 0), m = b1/a11. The convergence test of eqs 17-18
(σ/|E| ≤ Δ over the last M estimates) raises `converged`; with `resetting` on it also holds that
estimate as `mass_estimate` and restarts the filters so that the next payload change is tracked.
The filters grow like τ⁴ and A like τ⁹; they restart at the latest after `max_window` seconds,
so a run of hours never overflows. Both identifiers take no sample before `identify_from`: paper
B's experiment 3 identifies the link from the hit on, and its times count from there.

LeastSquaresMassIdentifier (section 4.5): recursive least squares on eq. 19,
Γ = m (l² θt'' + g l cos θt) + ν θt' (the paper's eq. 19 drops the l of the gravity term; eq. 1
has it), optionally with every term low-pass filtered by a second-order Butterworth filter of
cut-off `cutoff_frequency` (eq. 20; scipy.signal.butter, bilinear transform; 0 means no filter).
θt' and θt'' are central differences over ±N = `difference_span` samples, and cos θt and Γ are
taken at the same, middle sample, so the estimate lags the data by N samples:
    θt'[k−N] = (θ[k] − θ[k−2N]) / (2 N Ts),   θt''[k−N] = (θ[k] − 2 θ[k−N] + θ[k−2N]) / (N Ts)².
The paper says only "numerical differentiation". Differences over one sample put the encoder's
quantization into θt'' as spikes of q/Ts² (383 rad/s² for 4096 counts, against accelerations of a
few rad/s²): least squares then ends near 0 kg in experiments 1 and 2 whatever the strain-gauge
noise. N = 20 (±40 ms) is the shortest of 1, 5, 10, 20 at which it converged there (measured on
co-simulated records); it attenuates the link's mode (6 Hz for m2) by 17 % in θt''.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

from ..model import Model
from ..physics.gravity_link import GRAVITY, LINK_LENGTH, STIFFNESS
from ..precompute import precomputed
from ..variables import Variable

_COND_LIMIT = 1e10  # beyond this condition number of A, ν is taken as unidentifiable


def _solve(a11: float, a12: float, a22: float, b1: float, b2: float) -> tuple[float, float] | None:
    """[m, ν] from the 2x2 normal equations, or (m, 0) when only m is identifiable, or None."""
    if not a11 > 0:
        return None
    det = a11 * a22 - a12 * a12
    trace = a11 + a22
    if det > 0 and trace * trace / det < _COND_LIMIT:
        return (a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det
    return b1 / a11, 0.0


_COMMON = (
    Variable("link_length", "parameter", LINK_LENGTH, "m", "Link length l"),
    Variable("stiffness", "parameter", STIFFNESS, "N.m/rad", "Rotational stiffness c of the link"),
    Variable("gravity", "parameter", GRAVITY, "m/s2", "Acceleration of gravity g"),
    Variable("sample_time", "parameter", 0.002, "s", "Sample time Ts; the component must step at it"),
    Variable("initial_estimate", "parameter", 0.0, "kg", "Estimate shown until the data identify the mass"),
    Variable(
        "identify_from",
        "parameter",
        0.0,
        "s",
        "Time of the first sample taken (before it the identifier waits; e.g. the hit of experiment 3)",
    ),
    Variable("motor_angle", "input", 0.0, "rad", "Measured motor angle θm (encoder)"),
    Variable("coupling_torque", "input", 0.0, "N.m", "Measured coupling torque Γ (strain gauges)"),
)
_FEED = ("motor_angle", "coupling_torque")


def _waiting(identifier: Model, time: float) -> bool:
    """Before `identify_from`: the identifier takes no sample yet."""
    return time < identifier.identify_from - 1e-9


class AlgebraicMassIdentifier(Model):
    """Algebraic on-line identifier of the tip mass (paper B, eqs 3, 10, 15-18)."""

    default_stop_time = 2.0
    fixed_step = 0.002  # the sample time it is designed for
    sampled = True
    # what a sample's inputs give, computed once per instant, and the identification's running sums
    _pending: Any
    _state: dict[str, Any]
    variables = (
        *_COMMON,
        Variable("delta", "parameter", 0.015, "", "Convergence tolerance Δ on σ/|E| (eq. 18)"),
        Variable("window", "parameter", 150, "", "Samples M of the moving average and deviation (eq. 17)"),
        Variable("resetting", "parameter", False, "", "Hold the estimate and restart the filters on convergence"),
        Variable("max_window", "parameter", 20.0, "s", "Longest time between restarts of the filters"),
        Variable("mass_estimate", "output", 0.0, "kg", "Tip mass estimate", depends_on=_FEED),
        Variable("running_estimate", "output", 0.0, "kg", "Estimate of the current filter window", depends_on=_FEED),
        Variable("damping_estimate", "output", 0.0, "N.m.s/rad", "Estimate of the viscous damping ν", depends_on=_FEED),
        Variable("converged", "output", False, "", "The convergence test has been met (eqs 17-18)", depends_on=_FEED),
        Variable("convergence_count", "output", 0, "", "How often the convergence test has been met", depends_on=_FEED),
        Variable("time_since_reset", "output", 0.0, "s", "Time τ since the filters last restarted", depends_on=_FEED),
    )

    def initialize(self, start_time: float) -> None:
        for name in ("link_length", "stiffness", "sample_time", "max_window"):
            if not getattr(self, name) > 0:
                raise ValueError(f"parameter {name!r} = {getattr(self, name)!r}: must be > 0")
        if int(self.window) < 2 or not self.delta > 0:
            raise ValueError("parameters 'window' (>= 2) and 'delta' (> 0) define the convergence test")
        self._held = self.initial_estimate
        self._count = 0
        self._restart()
        self._pending = None
        self.update_outputs(start_time)

    def _restart(self) -> None:
        # committed state: samples since reset, z1..z8, last filter inputs, A, B, last estimates
        self._state = {
            "k": 0,
            "z": [0.0] * 8,
            "g": None,
            "A": (0.0, 0.0, 0.0),
            "B": (0.0, 0.0),
            "est": (self._held, 0.0),
        }
        self._history: deque[float] = deque()  # the last window - 1 committed estimates
        self._sums = [0.0, 0.0]  # their sum and sum of squares

    def _advance(self, theta_m: float, gamma: float) -> dict:
        """The state after taking the sample (θm, Γ) at τ = k Ts, from the committed state."""
        s = self._state
        ts, l, grav = self.sample_time, self.link_length, self.gravity
        k = s["k"]
        tau = k * ts
        theta = theta_m - gamma / self.stiffness  # eq. 3
        g = (tau * tau * gamma, theta, tau * theta, tau * tau * theta, tau * tau * math.cos(theta))
        z = list(s["z"])
        if s["g"] is not None:
            g0 = s["g"]
            h = 0.5 * ts
            z2 = z[1] + h * (g0[0] + g[0])
            z[0] += h * (z[1] + z2)
            z[1] = z2
            z4 = z[3] + h * (2 * g0[1] + 2 * g[1])
            z[2] += h * ((z[3] - 4 * g0[2]) + (z4 - 4 * g[2]))
            z[3] = z4
            z6 = z[5] + h * (g0[4] + g[4])
            z[4] += h * (z[5] + z6)
            z[5] = z6
            z8 = z[7] + h * (-2 * g0[2] - 2 * g[2])
            z[6] += h * ((z[7] + g0[3]) + (z8 + g[3]))
            z[7] = z8
        q, beta, xi, eta = z[0], z[2] + g[3], z[4], z[6]
        p1, p2 = l * l * beta + grav * l * xi, eta
        a11, a12, a22 = s["A"]
        b1, b2 = s["B"]
        a11, a12, a22 = a11 + p1 * p1 * ts, a12 + p1 * p2 * ts, a22 + p2 * p2 * ts
        b1, b2 = b1 + p1 * q * ts, b2 + p2 * q * ts
        solved = _solve(a11, a12, a22, b1, b2)
        est = solved if solved is not None and all(map(math.isfinite, solved)) else s["est"]
        return {"k": k + 1, "z": z, "g": g, "A": (a11, a12, a22), "B": (b1, b2), "est": est, "tau": tau}

    def _sample(self, time: float) -> dict:
        key = (time, self.motor_angle, self.coupling_torque)
        if self._pending is None or self._pending[0] != key:
            self._pending = (key, self._advance(self.motor_angle, self.coupling_torque))
        return self._pending[1]

    def _converges(self, estimate: float) -> bool:
        """Eqs 17-18 over the committed estimates and `estimate`: σ/|E| <= Δ over the last M."""
        n = int(self.window)
        if len(self._history) < n - 1:
            return False
        total, squares = self._sums[0] + estimate, self._sums[1] + estimate * estimate
        mean = total / n
        variance = max(squares / n - mean * mean, 0.0)
        return mean != 0 and math.sqrt(variance) / abs(mean) <= self.delta

    def _remember(self, estimate: float) -> None:
        self._history.append(estimate)
        self._sums[0] += estimate
        self._sums[1] += estimate * estimate
        if len(self._history) > int(self.window) - 1:
            old = self._history.popleft()
            self._sums[0] -= old
            self._sums[1] -= old * old

    def update_outputs(self, time: float) -> None:
        if _waiting(self, time):
            self.mass_estimate = self.running_estimate = self._held
            return
        new = self._sample(time)
        m, nu = new["est"]
        converged_now = new["k"] > 2 and self._converges(m)
        self.running_estimate, self.damping_estimate = m, nu
        self.time_since_reset = new["tau"]
        self.convergence_count = self._count + int(converged_now)
        self.converged = self.convergence_count > 0
        if self.resetting and self.convergence_count > 0:
            self.mass_estimate = m if converged_now else self._held
        else:
            self.mass_estimate = m

    def step(self, time: float, step_size: float) -> None:
        if _waiting(self, time):
            return
        self.update_outputs(time)
        new = self._pending[1]
        m = new["est"][0]
        converged_now = self.convergence_count > self._count
        self._pending = None
        if converged_now:
            self._count += 1
            self._held = m
            if self.resetting:
                self._restart()
                return
        self._state = new
        self._remember(m)
        if new["tau"] + self.sample_time > self.max_window:
            if not self._count:
                self._held = m
            self._restart()


@precomputed
def prefilter_coefficients(cutoff_frequency: float, sample_time: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(b, a) of the second-order Butterworth low-pass F of eq. 20, by the bilinear transform."""
    from scipy.signal import butter

    b, a = butter(2, cutoff_frequency, fs=1.0 / sample_time)
    return tuple(map(float, b)), tuple(map(float, a))


class LeastSquaresMassIdentifier(Model):
    """Recursive least squares on eq. 19 with numerical derivatives, optionally prefiltered (eq. 20)."""

    default_stop_time = 2.0
    fixed_step = 0.002  # the sample time it is designed for
    sampled = True
    runtime_imports = ("scipy.signal",)  # the Butterworth prefilter, at a cut-off the build did not store
    precompute_cases = ({"cutoff_frequency": 10.0},)  # the paper's filtered least squares (Figs 8-10)
    _pending: Any
    _state: dict[str, Any]
    _b: Any  # the prefilter's coefficients (None: no prefilter)
    _a: Any
    variables = (
        *_COMMON,
        Variable("cutoff_frequency", "parameter", 0.0, "Hz", "Cut-off of the Butterworth prefilter; 0: none"),
        Variable("difference_span", "parameter", 20, "", "Half-width N in samples of the central differences"),
        Variable("mass_estimate", "output", 0.0, "kg", "Tip mass estimate", depends_on=_FEED),
        Variable("damping_estimate", "output", 0.0, "N.m.s/rad", "Estimate of the viscous damping ν", depends_on=_FEED),
    )

    def initialize(self, start_time: float) -> None:
        if not self.sample_time > 0 or not self.stiffness > 0:
            raise ValueError("parameters 'sample_time' and 'stiffness' must be > 0")
        nyquist = 0.5 / self.sample_time
        if not 0 <= self.cutoff_frequency < nyquist:
            raise ValueError(
                f"parameter 'cutoff_frequency' = {self.cutoff_frequency!r} Hz: give 0 (no filter) "
                f"or a value below the Nyquist frequency {nyquist:g} Hz"
            )
        if int(self.difference_span) < 1:
            raise ValueError(f"parameter 'difference_span' = {self.difference_span!r}: give at least 1 sample")
        self._span = int(self.difference_span)
        if self.cutoff_frequency > 0:
            self._b, self._a = prefilter_coefficients(float(self.cutoff_frequency), float(self.sample_time))
        else:
            self._b = self._a = None
        self._state = {
            "samples": (),
            "filt": None,
            "R": (0.0, 0.0, 0.0),
            "r": (0.0, 0.0),
            "est": (self.initial_estimate, 0.0),
        }
        self._pending = None
        self.update_outputs(start_time)

    def _filter(self, state: tuple[Any, ...] | None, x: tuple[float, float, float]) -> tuple[tuple[Any, ...], Any]:
        """One sample of the biquad on each of the three signals; returns (outputs, new state)."""
        if self._b is None:
            return x, state
        b0, b1, b2 = self._b
        _, a1, a2 = self._a
        if state is None:  # start as if each signal had been constant before
            gain = (b0 + b1 + b2) / (1 + a1 + a2)
            state = tuple((xi, xi, gain * xi, gain * xi) for xi in x)
        out, new = [], []
        for xi, (x1, x2, y1, y2) in zip(x, state):
            y = b0 * xi + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2
            out.append(y)
            new.append((xi, x1, y, y1))
        return tuple(out), tuple(new)

    def _advance(self, theta_m: float, gamma: float) -> dict:
        s = self._state
        n = self._span
        samples = (s["samples"] + ((theta_m - gamma / self.stiffness, gamma),))[-(2 * n + 1) :]  # eq. 3
        new = dict(s, samples=samples)
        if len(samples) < 2 * n + 1:
            return new
        ts, l = self.sample_time, self.link_length
        (first, _), (theta, gamma), (last, _) = samples[0], samples[n], samples[-1]
        rate = (last - first) / (2 * n * ts)
        acc = (last - 2 * theta + first) / (n * ts) ** 2
        (y, p1, p2), new["filt"] = self._filter(
            s["filt"], (gamma, l * l * acc + self.gravity * l * math.cos(theta), rate)
        )
        r11, r12, r22 = s["R"]
        q1, q2 = s["r"]
        new["R"] = (r11 + p1 * p1, r12 + p1 * p2, r22 + p2 * p2)
        new["r"] = (q1 + p1 * y, q2 + p2 * y)
        solved = _solve(*new["R"], *new["r"])
        if solved is not None and all(map(math.isfinite, solved)):
            new["est"] = solved
        return new

    def update_outputs(self, time: float) -> None:
        if _waiting(self, time):  # the initial estimate
            return
        key = (time, self.motor_angle, self.coupling_torque)
        if self._pending is None or self._pending[0] != key:
            self._pending = (key, self._advance(self.motor_angle, self.coupling_torque))
        self.mass_estimate, self.damping_estimate = self._pending[1]["est"]

    def step(self, time: float, step_size: float) -> None:
        if _waiting(self, time):
            return
        self.update_outputs(time)
        self._state = self._pending[1]
        self._pending = None
