"""FilterBankSupervisor: the self-tuning regulator's identification and decision from a bank of
Kalman filters (flexfmu/control/filter_bank.py), in place of ESPRIT and the Supervisor.

While the gripper holds the pendulum (`pendulum_release` below 0.5, or `pendulum_lock` above it)
the rigid design is scheduled. From the sample it is let go, each candidate pendulum's filter runs
on the measured payload position, orientation and hub rate and the commanded hub torque, and
`decision_time` later (1.3 s) the candidate of least prediction error, refined between the grid's
points, gives the frequency of the swing at its amplitude. A large swing runs slower than the
linear pendulum: the frequency is raised by 1/(1 − c θ²), θ the amplitude of the best candidate's
pendulum-angle estimate over the last 0.5 s, c measured on the noise-free nonlinear models
(flexfmu/models/swing_calibration.py, `filter_bank_slowdown`). The pendulum's length then
schedules the controller's design (`pendulum_length_estimate`). A swing below `min_swing`, or a
least cost on the bank's edge (a pendulum outside 1.2-2.8 Hz), schedules nothing.

Every identification also runs the arm with the pendulum locked (flexfmu/control/filter_bank.py
`locked_bank`) on the same samples: a pendulum is identified only if the best free one explains
them better by at least `evidence` (a log-likelihood ratio), so that a pendulum let go hanging
still, or a push on a locked pad, schedules nothing.

`let_go` 'told' (the default): it is told of the let-go by `pendulum_release`, as the Supervisor is
told of a catch, and identifies once per let-go. 'detected': it finds the let-go in the data, as
ESPRIT does: until it has adapted, a Kalman filter of the locked arm runs on the measurements and
the torque, and when a CUSUM of its innovations alarms (`OnsetDetector`), the identification starts
`ONSET_LEAD` samples before the alarm (how early it alarms: docs/paper_a.md). It then also identifies a pendulum that a push sets swinging.
Either way a catch (`pendulum_lock`) brings the rigid design back, and what follows is identified
afresh.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from ..model import Model
from ..variables import Variable

ONSET_LEAD = 3  # samples before the onset detector's alarm the identification starts from


class FilterBankSupervisor(Model):
    """Prediction-error identification of the pendulum from its let-go, and gain scheduling."""

    default_stop_time = 5.0
    fixed_step = 1 / 60
    sampled = True
    # the build stores the bank and the swing correction for the default parameters; others are
    # computed at start-up (the arm's modes, matrix exponentials, the calibration's rigid design)
    runtime_imports = ("control", "scipy.linalg")
    _runs: Any  # (free, locked) identifications under way (None: none)
    adapted: bool
    variables = (
        Variable("decision_time", "parameter", 1.3, "s", "From the let-go to the identification"),
        Variable("min_swing", "parameter", 0.1, "rad", "Smallest swing amplitude that is identified"),
        Variable(
            "swing_slowdown",
            "parameter",
            -1.0,
            "",
            "c of the large-swing correction 1/(1 - c theta^2); negative: measured on the models",
        ),
        Variable("torque_noise", "parameter", 0.0005, "N.m", "Filters' process noise on the hub torque"),
        Variable("bob_noise", "parameter", 0.002, "N", "Filters' process noise on the bob"),
        Variable(
            "evidence",
            "parameter",
            100.0,
            "",
            "Least log-likelihood ratio of the best free pendulum over the locked arm to identify a swing",
        ),
        Variable(
            "let_go",
            "parameter",
            "told",
            description="'told': the let-go is pendulum_release rising above 0.5; 'detected': found in the data",
        ),
        Variable("sample_time", "parameter", 1 / 60, "s", "Sample time; the component must step at it"),
        Variable("payload_position_measured", "input", 0.0, "m", "Vision: payload position"),
        Variable("payload_orientation_measured", "input", 0.0, "rad", "Vision: payload orientation"),
        Variable("hub_rate_measured", "input", 0.0, "rad/s", "Hub rate sensor"),
        Variable("hub_torque", "input", 0.0, "N.m", "Controller: the hub torque it commands"),
        Variable(
            "pendulum_release",
            "input",
            1.0,
            "",
            "The gripper has let the pendulum go while above 0.5 (unconnected: free from the start)",
        ),
        Variable("pendulum_lock", "input", 0.0, "", "The gripper holds the pendulum again while above 0.5"),
        Variable("identifying", "output", False, "", "The filters are running (from a let-go to the decision)"),
        Variable("adapted", "output", False, "", "The controller has been scheduled for a pendulum"),
        Variable("pendulum_length_estimate", "output", 0.0, "m", "Identified pendulum length (0: rigid payload)"),
        Variable(
            "pendulum_frequency",
            "output",
            0.0,
            "Hz",
            "sqrt(g/l)/2pi of the identified pendulum; 0 when none was identified",
        ),
        Variable("swing_amplitude", "output", 0.0, "rad", "Amplitude of the swing at the identification"),
        Variable(
            "swing_evidence",
            "output",
            0.0,
            "",
            "Log-likelihood ratio of the best free pendulum over the locked arm at the identification",
        ),
        Variable("adaptations", "output", 0, "", "How often a design has been scheduled"),
    )

    def initialize(self, start_time: float) -> None:
        from ..control.filter_bank import bank, gains, locked_bank, onset_detector

        if abs(self.sample_time - self.fixed_step) > 1e-12:
            raise ValueError(f"parameter 'sample_time' = {self.sample_time!r}: the filters are sampled at 1/60 s")
        if not 0.2 <= self.decision_time <= 5.0:
            raise ValueError(f"parameter 'decision_time' = {self.decision_time!r} s: give 0.2 to 5 s")
        if not self.torque_noise > 0 or not self.bob_noise > 0 or not self.min_swing >= 0:
            raise ValueError("parameters 'torque_noise' and 'bob_noise' must be above 0, 'min_swing' at least 0")
        if self.let_go not in ("told", "detected"):
            raise ValueError(
                f"parameter 'let_go' = {self.let_go!r}: give 'told' (pendulum_release says when) or "
                "'detected' (found in the measurements)"
            )
        self._steps = round(self.decision_time / self.sample_time)
        self._bank = bank(float(self.torque_noise), float(self.bob_noise))
        self._locked = locked_bank(float(self.torque_noise))
        # the gains are the same for every identification
        self._tables = gains(self._bank, self._steps), gains(self._locked, self._steps)
        if self.swing_slowdown < 0:
            from .swing_calibration import filter_bank_slowdown

            self._slowdown = filter_bank_slowdown(
                float(self.decision_time), float(self.torque_noise), float(self.bob_noise)
            )
        else:
            self._slowdown = float(self.swing_slowdown)
        self._runs = None  # (free, locked) identifications under way, from a let-go to the decision
        self._detector = onset_detector() if self.let_go == "detected" else None
        # told: a pendulum free at the start is let go at the first sample; detected: nothing is told but a catch
        self._held = self._held_now() if self._detector is not None else True
        self._recent: deque = deque(maxlen=ONSET_LEAD + 1)  # (measured, torque): the detected onset's lead

    def _held_now(self) -> bool:
        if self.let_go == "detected":
            return self.pendulum_lock > 0.5
        return self.pendulum_release < 0.5 or self.pendulum_lock > 0.5

    def step(self, time: float, step_size: float) -> None:
        if abs(step_size - self.sample_time) > 1e-9:
            raise ValueError(
                f"the filter bank samples at {self.sample_time:.6g} s; it was stepped with {step_size:.6g} s"
            )
        measured = np.array([self.payload_position_measured, self.payload_orientation_measured, self.hub_rate_measured])
        alarm = None
        if self._detector is not None:  # every sample, so that its estimate is fresh whenever it is needed
            self._recent.append((measured, self.hub_torque))
            alarm = self._detector.update(measured, self.hub_torque)
        held, was_held = self._held_now(), self._held
        self._held = held
        if held:
            self._runs = None
            self.identifying = False
            if self.adapted:  # caught: a rigid payload
                self.adapted = False
                self._schedule(0.0, 0.0)
            return
        if was_held:  # let go now (told, or the catch ended): every candidate starts from an unknown state
            self._start([])
        elif alarm is not None and not self.adapted and self._runs is None:  # a let-go found in the data
            self._start(list(self._recent)[:-1])
        if self._runs is None:
            return
        for run in self._runs:
            run.update(measured, self.hub_torque)
        if self._runs[0].done:
            self._decide()

    def _start(self, lead: list) -> None:
        """Start identifying, from the samples in `lead` (the detected onset's) and then this one."""
        from ..control.filter_bank import AMPLITUDE_WINDOW, Identification

        amplitude_samples = round(AMPLITUDE_WINDOW / self.sample_time)
        self._runs = (
            Identification(self._bank, self._steps, amplitude_samples, self._tables[0]),
            Identification(self._locked, self._steps, amplitude_samples, self._tables[1]),
        )
        for measured, torque in lead:
            for run in self._runs:
                run.update(measured, torque)
        self.identifying = True

    def _decide(self) -> None:
        free, locked = self._runs
        self._runs = None
        self.identifying = False
        swing, theta = free.result()
        self.swing_amplitude = theta
        self.swing_evidence = float(locked.cost[0] - np.min(free.cost))
        if math.isnan(swing) or theta < self.min_swing or self.swing_evidence < self.evidence:
            self.pendulum_frequency = 0.0
            if self._detector is not None:  # the locked arm's filter goes on from what the window showed
                self._detector.restart(locked.x[0])
            return
        frequency = swing / (1 - self._slowdown * min(theta, math.radians(60)) ** 2)
        self.adapted = True
        self._schedule(frequency, self._bank.gravity / (2 * math.pi * frequency) ** 2)

    def _schedule(self, frequency: float, length: float) -> None:
        self.adaptations += 1
        self.pendulum_frequency = frequency
        self.pendulum_length_estimate = length
