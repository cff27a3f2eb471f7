"""EspritIdentifier: detects a lightly damped pole in the critical region of the s-plane from the
closed-loop signals (paper A, section 4 and Appendix C; flexfmu/control/esprit.py).

It keeps the last `window` samples (2 s at 60 Hz) of the commanded reference (the exogenous input)
and of the measured payload position, payload orientation and hub rate, and every `update_every`
samples (10 Hz) runs ESPRIT on them. Each output channel is divided by its own noise level,
estimated from the window (`channel_scaling` 'noise'), so that the noise is alike in every channel,
as the noise floor of the singular values assumes; 'rms' divides by the channel's RMS instead (the
sensor with the least signal then brings the most noise). A pole whose frequency and damping lie in
the critical region, and whose mode carries at least `min_share` of the window's energy, raises
`detected`; `critical_frequency` and `critical_damping` give the least damped such pole, and they
and `critical_amplitude` are 0 after an update that detects nothing (never a stale value). The share
test keeps the spurious poles that a noise-floor order fit places in the region (they carry a few
per cent) from counting after large disturbances. The region reaches down to negative damping: a
window that holds the onset of a swing (the release, an impulse) fits it as a growing mode.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from ..control import region as adaptation
from ..model import Model
from ..variables import Variable

N_SINGULAR = 6


class EspritIdentifier(Model):
    """ESPRIT subspace identifier of the excited closed-loop poles, with critical-region detection."""

    default_stop_time = 5.0
    fixed_step = 1 / 60  # the sample time it is designed for
    sampled = True
    variables = (
        Variable("window", "parameter", 120, "", "Samples in the window (120: 2 s at 60 Hz)"),
        Variable("update_every", "parameter", 6, "", "Samples between updates (6: 10 Hz at 60 Hz)"),
        Variable("block_rows", "parameter", 30, "", "Block rows of the Hankel matrices"),
        Variable("max_order", "parameter", 20, "", "Largest model order the noise floor may give"),
        Variable(
            "channel_scaling",
            "parameter",
            "noise",
            description="'noise': each output over its noise level in the window; 'rms': over its RMS",
        ),
        Variable("order_rule", "parameter", "floor", description="'floor' (noise floor) or 'gap' (largest gap)"),
        Variable("floor_factor", "parameter", 4.0, "", "Singular values above this many noise floors count"),
        Variable(
            "min_share",
            "parameter",
            0.15,
            "",
            "Least share of the window's energy a critical pole's mode must carry to count",
        ),
        Variable("region_f_min", "parameter", adaptation.REGION_F_MIN, "Hz", "Critical region: lowest frequency"),
        Variable("region_f_max", "parameter", adaptation.REGION_F_MAX, "Hz", "Critical region: highest frequency"),
        Variable("region_zeta_min", "parameter", adaptation.REGION_ZETA_MIN, "", "Critical region: lowest damping"),
        Variable("region_zeta_max", "parameter", adaptation.REGION_ZETA_MAX, "", "Critical region: highest damping"),
        Variable("sample_time", "parameter", 1 / 60, "s", "Sample time; the component must step at it"),
        Variable("reference", "input", 0.0, "m", "Commanded payload position (the exogenous input)"),
        Variable("payload_position_measured", "input", 0.0, "m", "Vision: payload position"),
        Variable("payload_orientation_measured", "input", 0.0, "rad", "Vision: payload orientation"),
        Variable("hub_rate_measured", "input", 0.0, "rad/s", "Hub rate sensor"),
        Variable("order", "output", 0, "", "Order of the excited dynamics in the last window"),
        Variable(
            "critical_frequency",
            "output",
            0.0,
            "Hz",
            "Frequency of the pole found in the critical region; 0 when none is (detected = 0)",
        ),
        Variable(
            "critical_damping",
            "output",
            0.0,
            "",
            "Damping ratio of the pole found in the critical region; 0 when none is",
        ),
        Variable(
            "critical_amplitude",
            "output",
            0.0,
            "m",
            "Amplitude of that pole's mode in the measured payload position at the window's end; 0 when none",
        ),
        Variable("detected", "output", False, "", "A pole lies in the critical region"),
        Variable("updates", "output", 0, "", "Updates so far"),
        *(
            Variable(f"singular_value_{i}", "output", 0.0, "", f"Singular value {i} of Y U-perp (Fig. 15)")
            for i in range(1, N_SINGULAR + 1)
        ),
    )

    def initialize(self, start_time: float) -> None:
        if int(self.window) < 3 * int(self.block_rows) or int(self.block_rows) < 2:
            raise ValueError("parameters 'window' and 'block_rows': need block_rows >= 2 and window >= 3 block_rows")
        if self.channel_scaling not in ("noise", "rms"):
            raise ValueError(f"parameter 'channel_scaling' = {self.channel_scaling!r}: give 'noise' or 'rms'")
        if int(self.max_order) < 1:
            raise ValueError(f"parameter 'max_order' = {self.max_order!r}: give at least 1")
        if self.order_rule not in ("floor", "gap"):
            raise ValueError(f"parameter 'order_rule' = {self.order_rule!r}: give 'floor' or 'gap'")
        if not self.region_f_min < self.region_f_max or not self.region_zeta_min < self.region_zeta_max:
            raise ValueError(
                "the critical region is empty: give region_f_min < region_f_max and region_zeta_min < region_zeta_max"
            )
        self._samples: deque[tuple[float, float, float, float]] = deque(maxlen=int(self.window))
        self._count = 0

    def _channel_scale(self, y: np.ndarray) -> np.ndarray:
        """What each output channel is divided by (0: the channel is constant and left out)."""
        from ..control.esprit import noise_std

        rms = np.sqrt(np.mean((y - y.mean(axis=0)) ** 2, axis=0))
        if self.channel_scaling == "rms":
            return rms
        noise = noise_std(y)
        # a noise-free channel no rougher than a parabola has zero third differences: its RMS stands in
        return np.where(noise > 1e-9 * np.maximum(rms, 1e-300), noise, rms)

    def _update(self) -> None:
        from ..control.esprit import esprit

        data = np.array(self._samples)
        u, y = data[:, :1], data[:, 1:]
        scale = self._channel_scale(y)
        y = y[:, scale > 0] / scale[scale > 0]
        self.detected = False
        self.critical_frequency = self.critical_damping = self.critical_amplitude = 0.0
        self.updates += 1
        if y.shape[1] == 0:  # every channel constant: nothing is excited
            self.order = 0
            return
        r = esprit(
            y, u, self.sample_time, int(self.block_rows), self.order_rule, self.floor_factor, int(self.max_order)
        )
        self.order = int(r.order)
        for i in range(N_SINGULAR):
            setattr(self, f"singular_value_{i + 1}", float(r.singular_values[i]) if i < len(r.singular_values) else 0.0)
        found = r.in_region(
            self.region_f_min, self.region_f_max, self.region_zeta_max, self.region_zeta_min, self.min_share
        )
        self.detected = bool(len(found))
        if len(found):
            pole = min(found, key=lambda p: -p.real / abs(p))
            self.critical_frequency = float(pole.imag / (2 * np.pi))
            self.critical_damping = float(-pole.real / abs(pole))
            k = int(np.argmin(np.abs(r.poles - pole)))
            amplitudes = r.amplitudes if r.amplitudes is not None else np.zeros(len(r.poles))
            self.critical_amplitude = float(amplitudes[k] * scale[0]) if scale[0] > 0 else 0.0

    def step(self, time: float, step_size: float) -> None:
        if abs(step_size - self.sample_time) > 1e-9:
            raise ValueError(f"ESPRIT samples at {self.sample_time:.6g} s; it was stepped with {step_size:.6g} s")
        self._samples.append(
            (self.reference, self.payload_position_measured, self.payload_orientation_measured, self.hub_rate_measured)
        )
        self._count += 1
        if len(self._samples) == int(self.window) and self._count % int(self.update_every) == 0:
            self._update()
