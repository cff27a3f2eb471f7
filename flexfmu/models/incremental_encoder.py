"""IncrementalEncoder: a code disc of N lines read by a counter, as paper B's outer encoder.

Paper B, section 4.1: "the outer encoder has a relatively low resolution of 1024
pulses/revolution". An incremental encoder gives two square waves, A and B, a quarter period
apart (90° electrical). A counter reads them with a decoding factor d:

- d = 1: rising edges of A, one count per pulse;
- d = 2: both edges of A;
- d = 4: quadrature, every edge of A and B, four counts per pulse (the default).

One count is q = 2π / (N d). The edges are fixed on the disc: counting from the zero angle, the
first lies `edge_offset` counts on, and the counter holds the edges passed: 0.5 centres the
reading (the angle error lies within ±q/2), 1 truncates it (the reading is never above the angle). With quadrature decoding, an error φ of B's phase moves B's edges by φ/90° of a count, so the
counts alternate between (1 + φ/90°) q and (1 − φ/90°) q wide; encoder data sheets give it as a
phase tolerance (e.g. 90° ± 45° electrical). The counter reads the angle of the step start: the
output is count × q, with direct feedthrough.
"""

from __future__ import annotations

import math

from ..model import Model
from ..variables import Variable

DECODINGS = (1, 2, 4)


class IncrementalEncoder(Model):
    """Angle counted by an incremental encoder with N pulses per revolution and decoding factor d."""

    variables = (
        Variable(
            "pulses_per_revolution", "parameter", 1024, "", "Lines N of the code disc: pulses per channel per turn"
        ),
        Variable(
            "counts_per_pulse",
            "parameter",
            4,
            "",
            "Decoding factor d: 1 (rising edges of A), 2 (both edges of A) or 4 (quadrature)",
        ),
        Variable(
            "edge_offset",
            "parameter",
            0.5,
            "",
            "First edge after the zero angle, in counts (0 to 1]: 0.5 centres the error, 1 truncates",
        ),
        Variable(
            "quadrature_phase_error",
            "parameter",
            0.0,
            "",
            "Error of B's 90 deg electrical phase, in electrical degrees (|error| < 90); quadrature only",
        ),
        Variable("true_angle", "input", 0.0, "rad", "Angle of the shaft"),
        Variable(
            "measured_angle",
            "output",
            0.0,
            "rad",
            "Counted angle: count times the count step",
            depends_on=("true_angle",),
        ),
        Variable("count", "output", 0, "", "Counter value", depends_on=("true_angle",)),
    )

    def initialize(self, start_time: float) -> None:
        n, d = self.pulses_per_revolution, self.counts_per_pulse
        if int(n) != n or n < 1:
            raise ValueError(f"parameter 'pulses_per_revolution' = {n!r}: give a whole number of lines, at least 1")
        if d not in DECODINGS:
            raise ValueError(f"parameter 'counts_per_pulse' = {d!r}: give 1, 2 or 4 (quadrature)")
        if not 0 < self.edge_offset <= 1:
            raise ValueError(f"parameter 'edge_offset' = {self.edge_offset!r}: give a fraction of a count in (0, 1]")
        phase = self.quadrature_phase_error
        if not -90 < phase < 90:
            raise ValueError(f"parameter 'quadrature_phase_error' = {phase!r}: give less than 90 electrical degrees")
        if phase and d != 4:
            raise ValueError(
                f"parameter 'quadrature_phase_error' = {phase!r}: B's phase counts only with "
                "counts_per_pulse = 4; set it to 0"
            )
        self._step = 2 * math.pi / (int(n) * int(d))
        shift = phase / 90.0
        # edges inside one pulse, in counts from its first edge
        self._edges = {1: (0.0,), 2: (0.0, 1.0), 4: (0.0, 1.0 + shift, 2.0, 3.0 + shift)}[int(d)]
        self.update_outputs(start_time)

    @property
    def count_step(self) -> float:
        """One count, q = 2π / (N d), in rad."""
        return self._step

    def counts(self, angle: float) -> int:
        """The counter's value at `angle`: the edges at or below it, counting from the zero angle."""
        if not math.isfinite(angle):
            raise ValueError(f"input 'true_angle' = {angle!r}: the encoder needs a finite angle")
        u = angle / self._step - self.edge_offset
        d = len(self._edges)
        pulse = math.floor(u / d)
        within = u - pulse * d
        return pulse * d + sum(1 for e in self._edges if e <= within)

    def update_outputs(self, time: float) -> None:
        self.count = self.counts(self.true_angle)
        self.measured_angle = self.count * self._step

    def step(self, time: float, step_size: float) -> None:
        self.update_outputs(time)
