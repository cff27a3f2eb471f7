"""LqgController: paper A's frequency-shaped LQG end-point controller, a bank of designs (rigid and
dynamic over pendulum lengths) selected by an input, switching without a bump.

Each sample (T = 1/60 s) the current estimator updates the prediction with the measurements of the
same instant (vision: payload position and orientation, two samples old by the 30 ms delay; hub
rate: fresh), and the hub torque is u = −Kx (x̂ − x_ref r) − Kf x_f with x_f the shaping-filter
state (flexfmu/control/lqg.py); the dynamic designs see the reference through their prefilter.
`design_length` picks the design: 0 (or less) the rigid design, otherwise (`design_selection`
'robust') the dynamic design whose pendulum root stays damped most over the estimate's frequency
± `frequency_uncertainty` (each design's root over 1.2-3.0 Hz is tabulated at build), or ('nearest')
the one whose length is nearest. The identified frequency carries an error of a few per cent,
the bank's designs are 0.0625 Hz apart, and a design below the pendulum's frequency loses its
damping faster than one above it, so 'robust' mostly takes the design at or just above the
estimate.

On a change the estimate carries over coordinate by coordinate (the pendulum's start at zero), a
prefilter the old design lacked starts at rest on the present reference, and the difference between
the old and the new design's torque at that instant decays with time constant `bump_time_constant`.
That decaying torque is an impulse on the air bearing's free rigid body, so it is kept short (0.1 s):
under the rigid design's soft position loop a longer one drifts the payload while a caught pendulum
is held (systems/paper_a/adaptive_relock.ssd).
`delay_in_estimator` false builds the bank as the paper did, without the vision delay in the Kalman
filter's model.

`handover_time` > 0 hands a switch to a dynamic design the pendulum's state instead of zero: the new
design's estimator is started that long before the switch, on the old design's prediction then with
the pendulum unknown (PENDULUM_UNKNOWN), and run as a time-varying Kalman filter over the
measurements and torques recorded since (a candidate estimator run in parallel). The design
then acts at once on the swing it finds; `handover_ramp` raises its pendulum feedback from zero over
that many seconds. Both are off by default: a handover settles the payload sooner after the swap
but makes the swap itself throw the payload much further (the trade-off, measured: report
paper-a-adaptive and docs/paper_a.md).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from ..model import Model
from ..precompute import precomputed
from ..variables import Variable

SAMPLE_TIME = 1 / 60
_FEED = ("payload_position_measured", "payload_orientation_measured", "hub_rate_measured", "reference", "design_length")
# sqrt(g/l) from 1.5 to 2.5 Hz in steps of 0.0625 Hz (at 0.125 Hz apart the worst seeds' pendulum still swung
# at 6-7 deg 3 s after the swap: report paper-a-adaptive)
# the pendulum's standard deviation at a handover's start (rad; the rate's is this times sqrt(g/l)): about the
# 45 deg release, so the filter takes the swing from the data
PENDULUM_UNKNOWN = 0.8
DEFAULT_LENGTHS = ",".join(f"{9.81 / (2 * math.pi * (1.5 + 0.0625 * i)) ** 2:.5f}" for i in range(17))


@precomputed
def _bank(lengths: tuple[float, ...], position_weight: float, delay_in_estimator: bool = True) -> dict:
    """The rigid design (key 0) and the dynamic designs: stored in the FMU for the default
    parameters, otherwise built once per process and parameter set (initialization may ask for them
    several times, and a sweep worker runs many systems). The designs are only read."""
    from ..control.lqg import Weights, design

    weights = Weights(payload_position=position_weight, model_vision_delay=delay_in_estimator)
    bank = {0.0: design(None, weights)}
    for length in lengths:
        bank[length] = design(length, weights)
    return bank


@precomputed
def _damping_tables(lengths: tuple[float, ...], position_weight: float, delay_in_estimator: bool = True) -> dict:
    """Per dynamic design of the bank, its pendulum root on plants of 1.2 to 3.0 Hz (flexfmu/control/roots.py
    dynamic_root_table, the supervisor's table; column 3 the damping): what 'robust' selects from."""
    from ..control.roots import dynamic_root_table

    bank = _bank(lengths, position_weight, delay_in_estimator)
    return {x: dynamic_root_table(bank[x]) for x in lengths}


class LqgController(Model):
    """Frequency-shaped LQG end-point controller with a bank of rigid and dynamic designs (paper A)."""

    default_stop_time = 5.0
    fixed_step = SAMPLE_TIME  # the sample time it is designed for
    sampled = True
    # the build stores the designs for the default parameters; others are designed at start-up
    runtime_imports = ("control", "scipy.linalg")
    _pending: Any  # what a sample's inputs give, computed once per instant
    _damping: Any  # design length -> its closed-loop damping table (None: no dynamic design)
    variables = (
        Variable(
            "design_lengths",
            "parameter",
            DEFAULT_LENGTHS,
            description="Pendulum lengths (m) of the dynamic designs, comma separated",
        ),
        Variable("bump_time_constant", "parameter", 0.1, "s", "Decay of the torque difference at a design switch"),
        Variable(
            "position_weight",
            "parameter",
            0.15,
            "m",
            "Bryson weight of the rigid design's payload position: smaller is a faster, stiffer design",
        ),
        Variable(
            "design_selection",
            "parameter",
            "robust",
            description="'robust': the design whose pendulum root is damped most in the worst case over "
            "frequency_uncertainty about the estimate; 'nearest': the nearest length",
        ),
        Variable(
            "frequency_uncertainty",
            "parameter",
            0.02,
            "",
            "Relative error of the estimated pendulum frequency that 'robust' allows for",
        ),
        Variable(
            "handover_time",
            "parameter",
            0.0,
            "s",
            "At a switch to a dynamic design its estimator starts this long before it, the pendulum unknown "
            "(0: the estimate carries over, the pendulum at zero)",
        ),
        Variable(
            "handover_ramp",
            "parameter",
            0.0,
            "s",
            "After a switch to a dynamic design its pendulum feedback rises from zero over this (0: at once)",
        ),
        Variable(
            "delay_in_estimator",
            "parameter",
            True,
            "",
            "The Kalman filter models the 30 ms vision delay; false: the paper's, without it",
        ),
        Variable("payload_position_measured", "input", 0.0, "m", "Vision: payload position (delayed)"),
        Variable("payload_orientation_measured", "input", 0.0, "rad", "Vision: payload orientation (delayed)"),
        Variable("hub_rate_measured", "input", 0.0, "rad/s", "Hub rate sensor"),
        Variable("reference", "input", 0.0, "m", "Commanded payload position"),
        Variable("design_length", "input", 0.0, "m", "Pendulum length to design for; 0 selects the rigid design"),
        Variable("hub_torque", "output", 0.0, "N.m", "Hub motor torque command", depends_on=_FEED),
        Variable(
            "active_design_length",
            "output",
            0.0,
            "m",
            "Pendulum length of the active design (0: rigid)",
            depends_on=_FEED,
        ),
    )

    def initialize(self, start_time: float) -> None:
        try:
            lengths = [float(x) for x in self.design_lengths.split(",") if x.strip()]
        except ValueError:
            raise ValueError(
                f"parameter 'design_lengths' = {self.design_lengths!r}: give lengths in m, comma separated"
            ) from None
        if any(not x > 0 for x in lengths):
            raise ValueError("parameter 'design_lengths': every length must be > 0")
        if self.design_selection not in ("robust", "nearest"):
            raise ValueError(f"parameter 'design_selection' = {self.design_selection!r}: give 'robust' or 'nearest'")
        if not 0 <= self.frequency_uncertainty < 0.5:
            raise ValueError(f"parameter 'frequency_uncertainty' = {self.frequency_uncertainty!r}: give 0 to 0.5")
        if not self.position_weight > 0:
            raise ValueError(f"parameter 'position_weight' = {self.position_weight!r} m: must be > 0")
        self._bank = _bank(tuple(lengths), float(self.position_weight), bool(self.delay_in_estimator))
        self._damping = (
            _damping_tables(tuple(lengths), float(self.position_weight), bool(self.delay_in_estimator))
            if self.design_selection == "robust"
            else None
        )
        self._selected: tuple[float, float] | None = None  # (estimate, design) of the last selection
        self._active = self._select(self.design_length)
        d = self._bank[self._active]
        self._xpred = np.zeros(d.n_estimator)  # prediction for the current sample
        self._xf = np.zeros(d.Af.shape[0])
        self._xr = d.settled_reference(self.reference)  # reference prefilter (dynamic designs)
        self._bump = 0.0
        self._pending = None
        if not self.handover_time >= 0 or not self.handover_ramp >= 0:
            raise ValueError(
                f"parameters 'handover_time' = {self.handover_time!r} s and 'handover_ramp' = "
                f"{self.handover_ramp!r} s: give 0 (off) or more"
            )
        # (prediction, measurements, torque, design) of the last handover_time: what a handover replays
        self._history: deque = deque(maxlen=int(round(self.handover_time / SAMPLE_TIME)))
        self._since_switch = math.inf  # s since the last switch
        self.update_outputs(start_time)

    def _select(self, length: float) -> float:
        if not length > 0:
            return 0.0
        dynamic = [x for x in self._bank if x > 0]
        if not dynamic:
            return 0.0
        if self.design_selection == "nearest":
            return min(dynamic, key=lambda x: abs(x - length))
        if self._selected is None or self._selected[0] != length:
            hz = (
                math.sqrt(9.81 / length)
                / (2 * math.pi)
                * np.linspace(1 - self.frequency_uncertainty, 1 + self.frequency_uncertainty, 9)
            )
            worst = {x: float(np.min(np.interp(hz, t[:, 0], t[:, 3]))) for x, t in self._damping.items()}
            self._selected = (length, max(dynamic, key=lambda x: worst[x]))
        return self._selected[1]

    @staticmethod
    def _carry(old, new, x: np.ndarray) -> np.ndarray:
        """An estimator state of design `old` in the coordinates of design `new`."""
        index = {name: i for i, name in enumerate(old.coordinates)}
        y = np.zeros(new.n_estimator)
        for j, name in enumerate(new.coordinates):
            if name in index:
                y[j] = x[index[name]]
        y[new.n_plant :] = x[old.n_plant :]  # the vision delay line
        return y

    def _torque(self, d, xhat: np.ndarray, xr: np.ndarray, since: float = math.inf) -> float:
        Kx, Kf = d.K[0, : d.n_plant], d.K[0, d.n_plant :]
        r = float(d.Cr[0] @ xr) if len(xr) else self.reference
        e = xhat[: d.n_plant] - d.reference * r
        if d.length and self.handover_ramp > 0 and since < self.handover_ramp:
            e = e.copy()
            for name in ("phi", "dphi"):
                e[d.coordinates.index(name)] *= since / self.handover_ramp
        return float(-Kx @ e - Kf @ self._xf)

    def _compute(self) -> dict:
        y = np.array([self.payload_position_measured, self.payload_orientation_measured, self.hub_rate_measured])
        active, xpred, bump, xr = self._active, self._xpred, self._bump, self._xr
        d = self._bank[active]
        wanted = self._select(self.design_length)
        if wanted != active:
            xhat_old = xpred + d.L @ (y - d.Cm @ xpred)
            before = self._torque(d, xhat_old, xr) + bump
            new = self._bank[wanted]
            if new.Ar.shape != d.Ar.shape:
                xr = new.settled_reference(self.reference)
            if (
                wanted > 0
                and self._history.maxlen
                and len(self._history) == self._history.maxlen
                and all(h[3] == active for h in self._history)
            ):  # the whole history under the old design
                xhat = self._handover(d, new, y)
            else:
                xpred = self._carry(d, new, xpred)
                xhat = xpred + new.L @ (y - new.Cm @ xpred)
            d, active, switched = new, wanted, True
            bump = before - self._torque(d, xhat, xr, 0.0)
        else:
            xhat = xpred + d.L @ (y - d.Cm @ xpred)
            switched = False
        since = 0.0 if switched else self._since_switch
        u = self._torque(d, xhat, xr, since) + bump
        return {"active": active, "xhat": xhat, "u": u, "bump": bump, "xr": xr, "y": y, "switched": switched}

    def _handover(self, old, new, y: np.ndarray) -> np.ndarray:
        """The new design's estimate now, from a time-varying Kalman filter of its model started
        `handover_time` ago on the old design's prediction then (the pendulum unknown), run over the
        measurements and torques recorded since."""
        x = self._carry(old, new, self._history[0][0])
        P = new.P.copy()
        pendulum = [new.coordinates.index("phi"), new.coordinates.index("dphi")]
        P[pendulum, :] = 0.0
        P[:, pendulum] = 0.0
        P[pendulum, pendulum] = np.array([1.0, 9.81 / new.length]) * PENDULUM_UNKNOWN**2
        C, V = new.Cm, new.V
        for _, yk, uk, _ in self._history:
            gain = P @ C.T @ np.linalg.inv(C @ P @ C.T + V)
            xhat = x + gain @ (yk - C @ x)
            P = P - gain @ C @ P
            x = new.Ad @ xhat + new.Bd[:, 0] * uk
            P = new.Ad @ P @ new.Ad.T + new.W
        gain = P @ C.T @ np.linalg.inv(C @ P @ C.T + V)
        return x + gain @ (y - C @ x)

    def update_outputs(self, time: float) -> None:
        key = (
            time,
            self.payload_position_measured,
            self.payload_orientation_measured,
            self.hub_rate_measured,
            self.reference,
            self.design_length,
        )
        if self._pending is None or self._pending[0] != key:
            self._pending = (key, self._compute())
        now = self._pending[1]
        self.hub_torque = now["u"]
        self.active_design_length = now["active"]

    def step(self, time: float, step_size: float) -> None:
        if abs(step_size - SAMPLE_TIME) > 1e-9:
            raise ValueError(
                f"the controller is designed for T = 1/60 s; it was stepped with {step_size:.6g} s "
                '(give it stepSize="1/60")'
            )
        self.update_outputs(time)
        now = self._pending[1]
        self._pending = None
        d = self._bank[now["active"]]
        if self._history.maxlen:
            self._history.append((self._xpred, now["y"], now["u"], self._active))
        self._since_switch = SAMPLE_TIME if now["switched"] else self._since_switch + SAMPLE_TIME
        self._active = now["active"]
        self._xpred = d.Ad @ now["xhat"] + d.Bd[:, 0] * now["u"]
        self._xf = d.Af @ self._xf + d.Bf[:, 0] * now["u"]
        self._xr = d.Ar @ now["xr"] + d.Br[:, 0] * self.reference if len(now["xr"]) else now["xr"]
        self._bump = (
            now["bump"] * math.exp(-SAMPLE_TIME / self.bump_time_constant) if self.bump_time_constant > 0 else 0.0
        )
