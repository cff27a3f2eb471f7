"""Sensor: sample-and-hold at its own rate, transport delay, quantization, offset, saturation, noise.

One model serves as the vision system, the encoder and the strain gauge. At every sample instant
t_k = start + k * sample_period (every step when sample_period is 0) it takes the input and forms

    m_k = saturate(quantize(gain * true_value + offset + noise_k))

with quantize(y) = quantization * round(y / quantization) (none when quantization is 0) and noise_k
Gaussian of standard deviation noise_std from a generator seeded by `seed` (same seed, same noise).
The output `measured_value` shows m_k from t_k + delay until the next sample is released. Before
the first release it shows the noise-free measurement of the initial input (the signal is taken as
constant before the start). Inputs are held over a step, so samples inside a step see the input of
the step start; with delay 0 the output reflects the input of the same instant (direct feedthrough).
For the delay to be exact to within one base tick, step the sensor at the base rate.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..model import Model
from ..variables import Variable

_EPS = 1e-9  # s


class Sensor(Model):
    """Sampled, delayed, quantized, noisy measurement of one signal."""

    # a parameter of this model, not Model.sample_period() (that is for sampled models; the sensor
    # holds its samples itself)
    sample_period: float  # type: ignore[assignment]
    variables = (
        Variable("sample_period", "parameter", 0.0, "s", "Time between samples; 0 samples at every step"),
        Variable("delay", "parameter", 0.0, "s", "Transport delay from sampling to output"),
        Variable("gain", "parameter", 1.0, "", "Scale factor applied to the measured quantity"),
        Variable("offset", "parameter", 0.0, "", "Offset added to the measurement (unit of the measured quantity)"),
        Variable("quantization", "parameter", 0.0, "", "Quantization step (unit of the measured quantity); 0: none"),
        Variable("noise_std", "parameter", 0.0, "", "Standard deviation of the Gaussian measurement noise"),
        Variable("saturation_min", "parameter", -1e12, "", "Lowest value the sensor can report"),
        Variable("saturation_max", "parameter", 1e12, "", "Highest value the sensor can report"),
        Variable("seed", "parameter", 0, "", "Seed of the noise generator"),
        Variable("true_value", "input", 0.0, "", "The quantity being measured"),
        Variable("measured_value", "output", 0.0, "", "The sampled, delayed measurement", depends_on=("true_value",)),
    )

    def initialize(self, start_time: float) -> None:
        for name in ("sample_period", "delay", "quantization", "noise_std"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"parameter {name!r} = {value!r}: must be finite and >= 0")
        if not self.saturation_min <= self.saturation_max:
            raise ValueError(
                f"saturation_min = {self.saturation_min!r} exceeds saturation_max = "
                f"{self.saturation_max!r}: give saturation_min <= saturation_max"
            )
        self._rng = np.random.default_rng(int(self.seed))
        self._start = start_time
        self._next_k = 0  # index of the next sample instant not yet taken
        self._released: deque[tuple[float, int]] = deque()  # (release time, sample index)
        self._committed: dict[int, float] = {}  # measured value of committed samples
        self._shown = self._measure(self.true_value, 0.0)
        self._pending: tuple[int, float, float] | None = None  # (k, t_k, noise) at the current instant
        self.update_outputs(start_time)

    def _measure(self, u: float, noise: float) -> float:
        y = self.gain * u + self.offset + noise
        if self.quantization > 0 and math.isfinite(y):  # round() is numpy's round half to even, on floats
            y = self.quantization * round(y / self.quantization)
        return float(min(max(y, self.saturation_min), self.saturation_max))

    def _instant(self, k: int, now: float) -> float:
        return now if self.sample_period == 0 else self._start + k * self.sample_period

    def _draw(self) -> float:
        return float(self._rng.normal(0.0, self.noise_std)) if self.noise_std > 0 else 0.0

    def update_outputs(self, time: float) -> None:
        if self._pending is None:
            t_k = self._instant(self._next_k, time)
            if t_k <= time + _EPS:
                self._pending = (self._next_k, t_k, self._draw())
        value = self._shown
        for release, k in self._released:
            if release > time + _EPS:
                break
            value = self._committed[k]
        if self._pending is not None and self._pending[1] + self.delay <= time + _EPS:
            value = self._measure(self.true_value, self._pending[2])
        self.measured_value = value

    def _commit(self, k: int, t_k: float, noise: float) -> None:
        self._committed[k] = self._measure(self.true_value, noise)
        self._released.append((t_k + self.delay, k))
        self._next_k = k + 1

    def step(self, time: float, step_size: float) -> None:
        self.update_outputs(time)
        if self._pending is not None:
            self._commit(*self._pending)
            self._pending = None
        end = time + step_size
        if self.sample_period > 0:  # further instants inside the step see the held input
            while self._instant(self._next_k, end) < end - _EPS:
                self._commit(self._next_k, self._instant(self._next_k, end), self._draw())
        while self._released and self._released[0][0] <= end + _EPS:
            _, k = self._released.popleft()
            self._shown = self._committed.pop(k)
