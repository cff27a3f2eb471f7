"""IncrementalEncoder: lines, decoding factor, edge phase and quadrature phase error."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu.models import IncrementalEncoder, Sensor


def encoder(**parameters) -> IncrementalEncoder:
    e = IncrementalEncoder()
    for name, value in parameters.items():
        setattr(e, name, value)
    e.initialize(0.0)
    return e


def read(model, angles: np.ndarray, source: str = "true_angle", reading: str = "measured_angle") -> np.ndarray:
    """What `model` reads, stepped at 2 ms, of the angles set on its input one per step."""
    out = []
    for k, a in enumerate(angles):
        setattr(model, source, float(a))
        model.update_outputs(0.002 * k)
        out.append(getattr(model, reading))
        model.step(0.002 * k, 0.002)
    return np.array(out)


@pytest.mark.parametrize("decoding", (1, 2, 4))
def test_counts_per_turn_are_lines_times_decoding(decoding):
    e = encoder(pulses_per_revolution=1024, counts_per_pulse=decoding)
    assert e.counts(2 * math.pi) - e.counts(0.0) == 1024 * decoding
    assert e.counts(-2 * math.pi) - e.counts(0.0) == -1024 * decoding
    assert e.count_step == pytest.approx(2 * math.pi / (1024 * decoding))


def test_centred_edges_read_as_rounding_to_the_nearest_count():
    # edge_offset 0.5 is the Sensor's quantization of the same step: the paper-B records are unchanged by it
    q = 2 * math.pi / 4096
    angles = np.random.default_rng(3).uniform(-2, 2, 2000)
    s = Sensor()
    s.quantization = q
    s.initialize(0.0)
    ours = read(encoder(), angles)
    assert np.array_equal(ours, read(s, angles, "true_value", "measured_value"))
    assert np.max(np.abs(ours - angles)) <= q / 2 + 1e-15


def test_an_edge_offset_of_one_count_truncates():
    e = encoder(edge_offset=1.0)
    q = e.count_step
    angles = np.linspace(0.001, 1.0, 997)
    error = read(e, angles) - angles
    assert np.all(error <= 1e-15) and np.all(error > -q)  # always below: floor, a bias of q/2


def test_the_quadrature_phase_error_makes_counts_unequal():
    e = encoder(quadrature_phase_error=30.0)  # B a third of a count late
    q = e.count_step
    angles = np.linspace(0.0, 8 * q, 80001)
    counts = np.array([e.counts(a) for a in angles])
    edges = angles[1:][np.diff(counts) == 1]
    widths = np.diff(edges) / q
    assert widths == pytest.approx(np.resize([4 / 3, 2 / 3], widths.size), abs=1e-3)
    assert counts[-1] - counts[0] == 8  # still four counts per pulse


@pytest.mark.parametrize(
    "parameters,words",
    [
        ({"counts_per_pulse": 3}, "give 1, 2 or 4"),
        ({"pulses_per_revolution": 0}, "at least 1"),
        ({"edge_offset": 0.0}, "(0, 1]"),
        ({"quadrature_phase_error": 95.0}, "less than 90"),
        ({"counts_per_pulse": 1, "quadrature_phase_error": 10.0}, "only with counts_per_pulse = 4"),
    ],
)
def test_bad_parameters_are_named(parameters, words):
    with pytest.raises(ValueError) as info:
        encoder(**parameters)
    assert words in str(info.value) and next(iter(parameters)) in str(info.value)


def test_a_non_finite_angle_is_refused():
    e = encoder()
    e.true_angle = math.nan
    with pytest.raises(ValueError, match="true_angle"):
        e.update_outputs(0.0)
