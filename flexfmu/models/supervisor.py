"""Supervisor: the self-tuning regulator's decision (paper A, section 4).

It starts with the rigid design (pendulum_length_estimate 0). When ESPRIT detects a steady pole in
the critical region in `persistence` consecutive updates, all within `tolerance` of their mean
frequency, it maps their mean frequency to a pendulum length through the closed loop of the rigid
design (eq. 13, an interpolation table from
flexfmu/control/adaptation.py), correcting for the slower swing of a large amplitude
(flexfmu/models/swing_calibration.py), and raises
`adapted`; the controller then switches to the design for that length. Nothing in the region,
nothing changes. With `readapt` it keeps identifying: `hold_off` after each adaptation (the ESPRIT
window holds the switch), a new run of steady detections is mapped through the table of the design
the controller runs (`active_design_length`, flexfmu/control/roots.py dynamic_design_roots); a
length whose pendulum frequency differs from the scheduled one by more than `tolerance` is
scheduled in turn (a pendulum that has changed), one within it changes nothing. Only detections
damped at most `readapt_damping` (the running design's own pendulum root is damped 7 % and more)
whose mode moves the payload by at least `readapt_amplitude` count then: after a catch, or with
the right design, ESPRIT fits small modes of the noise floor into the region, far smaller in the
payload than a changed pendulum swinging from 45 deg (the figures: docs/paper_a.md). A detection
damped less than
`steady_damping` (a growing pole: the window holds the onset of the swing, and its frequency is
still settling) neither counts towards the persistence nor breaks it.

A caught pendulum cannot be identified: under the dynamic design the locked plant leaves no lightly
damped pole in the region, and a pendulum at rest looks the same free or held. So the catch is an
input, `pendulum_lock` (the gripper's command, the signal that holds the pendulum): while it is
above 0.5 the supervisor schedules the rigid design (length 0) and ignores ESPRIT; when it falls the
pendulum is identified afresh through the rigid design's table, as at the first drop.
"""

from __future__ import annotations

import math
from collections import deque

from ..control.region import STEADY_DAMPING
from ..model import Model
from ..variables import Variable


class Supervisor(Model):
    """Detection persistence and gain scheduling of the self-tuning regulator."""

    default_stop_time = 5.0
    fixed_step = 1 / 60  # the identifier's sample time, at which it reads the detections
    sampled = True
    # the build stores the designs for the default parameters; others are designed at start-up
    runtime_imports = ("control", "scipy.linalg")
    adapted: bool
    variables = (
        Variable("persistence", "parameter", 5, "", "Consecutive detections needed to adapt (0.5 s at 10 Hz)"),
        Variable("tolerance", "parameter", 0.05, "", "Largest relative spread of the detected frequencies"),
        Variable(
            "steady_damping",
            "parameter",
            STEADY_DAMPING,
            "",
            "Detections damped less than this (growing: a swing's onset) are not identified from",
        ),
        Variable("position_weight", "parameter", 0.15, "m", "Position weight of the rigid design (for eq. 13)"),
        Variable("readapt", "parameter", True, "", "Keep identifying after an adaptation, and adapt again"),
        Variable("hold_off", "parameter", 2.5, "s", "After an adaptation, detections are not used for this long"),
        Variable(
            "readapt_damping",
            "parameter",
            0.02,
            "",
            "Under a dynamic design only detections damped at most this much count (a changed pendulum)",
        ),
        Variable(
            "readapt_amplitude",
            "parameter",
            0.002,
            "m",
            "Under a dynamic design only detections whose mode moves the payload at least this much count",
        ),
        Variable("detected", "input", False, "", "ESPRIT: a pole lies in the critical region"),
        Variable("critical_frequency", "input", 0.0, "Hz", "ESPRIT: frequency of that pole"),
        Variable("critical_damping", "input", 0.0, "", "ESPRIT: damping ratio of that pole"),
        Variable("critical_amplitude", "input", 0.0, "m", "ESPRIT: its mode's amplitude in the payload position"),
        Variable("updates", "input", 0, "", "ESPRIT: updates so far"),
        Variable(
            "active_design_length",
            "input",
            0.0,
            "m",
            "Controller: the pendulum length of the design it runs (for a second adaptation)",
        ),
        Variable(
            "pendulum_lock",
            "input",
            0.0,
            "",
            "The gripper holds the pendulum while above 0.5: the rigid design comes back; let go, it is "
            "identified afresh",
        ),
        Variable("adapted", "output", False, "", "The controller has been scheduled for a pendulum"),
        Variable("pendulum_length_estimate", "output", 0.0, "m", "Identified pendulum length (0: rigid payload)"),
        Variable("identified_frequency", "output", 0.0, "Hz", "Mean frequency of the detections that adapted"),
        Variable("adaptations", "output", 0, "", "How often the supervisor has scheduled a design"),
    )

    def initialize(self, start_time: float) -> None:
        from ..control.roots import rigid_design_roots
        from .swing_calibration import slowdown_coefficient

        if int(self.persistence) < 1 or not self.tolerance > 0:
            raise ValueError("parameters 'persistence' (>= 1) and 'tolerance' (> 0) define the adaptation rule")
        # the eq. 13 table and the swing correction (cached per process), now and not mid-run; with
        # readapt also the tables of the controller's default bank (a bank of other lengths has its
        # table computed when a second adaptation first needs it)
        rigid_design_roots(self.position_weight)
        self._slowdown = slowdown_coefficient(self.position_weight)
        if self.readapt:
            from ..control.roots import dynamic_design_roots
            from .lqg_controller import DEFAULT_LENGTHS

            for length in DEFAULT_LENGTHS.split(","):
                dynamic_design_roots(float(length), float(self.position_weight))
        if not self.hold_off >= 0:
            raise ValueError(f"parameter 'hold_off' = {self.hold_off!r} s: give 0 or more")
        self._seen = 0
        self._adapted_at = -float("inf")
        self._recent: deque[float] = deque(maxlen=int(self.persistence))

    def step(self, time: float, step_size: float) -> None:
        from ..control.adaptation import length_from_pole

        if self.pendulum_lock > 0.5:  # caught: a rigid payload, whatever ESPRIT sees; let go, a drop as the first
            if self.adapted:
                self.adapted = False
                self._schedule(time, 0.0, 0.0)
            self._recent.clear()
            return
        if self.updates == self._seen:
            return
        self._seen = self.updates
        if self.adapted and (not self.readapt or time < self._adapted_at + self.hold_off):
            return
        if not self.detected:
            self._recent.clear()
            return
        if self.critical_damping < self.steady_damping:
            return
        if self.adapted and (
            self.critical_damping > self.readapt_damping or self.critical_amplitude < self.readapt_amplitude
        ):
            self._recent.clear()  # the design's own, damped root, or a fit of the noise floor
            return
        self._recent.append(self.critical_frequency)
        if len(self._recent) < int(self.persistence):
            return
        mean = sum(self._recent) / len(self._recent)
        if max(abs(f - mean) for f in self._recent) > self.tolerance * mean:
            return
        if not self.adapted:
            length = length_from_pole(mean, self.position_weight, self.critical_amplitude, self._slowdown)
        else:  # under the design the controller runs: has the pendulum changed?
            from ..control.roots import dynamic_design_roots

            if not self.active_design_length > 0:
                return
            table = dynamic_design_roots(float(self.active_design_length), float(self.position_weight))
            length = length_from_pole(mean, self.position_weight, self.critical_amplitude, self._slowdown, table)
            if abs(math.sqrt(self.pendulum_length_estimate / length) - 1) <= self.tolerance:
                self._recent.clear()
                return
        self.adapted = True
        self._schedule(time, mean, length)

    def _schedule(self, time: float, frequency: float, length: float) -> None:
        """Schedule the design for `length` (0: the rigid design)."""
        self.adaptations += 1
        self._adapted_at = time
        self._recent.clear()
        self.identified_frequency = frequency
        self.pendulum_length_estimate = length
