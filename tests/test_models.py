"""Unit tests of the plain-Python models (no FMI involved)."""

from __future__ import annotations

import numpy as np
import pytest

from flexfmu.models import Scenario, Sensor
from flexfmu.models.scenario import parse_table


def run_sensor(sensor: Sensor, signal, step: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Drive a sensor the way the master does: set input, read output, step."""
    times, out = [], []
    sensor.true_value = signal(0.0)
    sensor.initialize(0.0)
    for k in range(n):
        t = k * step
        sensor.true_value = signal(t)
        sensor.update_outputs(t)
        times.append(t)
        out.append(sensor.measured_value)
        sensor.step(t, step)
    return np.array(times), np.array(out)


def test_sensor_delay_is_exact_on_the_tick_grid():
    s = Sensor()
    s.delay = 0.030
    t, y = run_sensor(s, lambda t: 1.0 if t >= 0.1 - 1e-12 else 0.0, 0.002, 200)
    first = t[np.argmax(y > 0.5)]
    assert first == pytest.approx(0.130, abs=1e-9)


def test_sensor_samples_and_holds_at_its_own_rate():
    s = Sensor()
    s.sample_period = 1 / 60
    t, y = run_sensor(s, lambda t: t, 0.001, 100)
    # the output is the input at the latest sample instant k/60 <= t; inputs are held over a
    # step, so an instant inside a step sees the input of that step's start
    instant = np.floor(t * 60 + 1e-9) / 60
    expected = np.floor(instant / 0.001 + 1e-9) * 0.001
    assert np.allclose(y, expected, atol=1e-12)
    assert np.count_nonzero(np.diff(y)) == 5  # samples at 1/60 .. 5/60 s within 0.1 s


def test_sensor_quantization_offset_and_saturation():
    s = Sensor()
    s.quantization, s.offset, s.saturation_max = 0.1, 0.02, 0.5
    _, y = run_sensor(s, lambda t: 0.31 + t, 0.1, 5)  # inputs 0.31 .. 0.71
    assert np.allclose(y, [0.3, 0.4, 0.5, 0.5, 0.5])


def test_sensor_noise_is_reproducible_from_the_seed_and_has_its_size():
    def noise(seed):
        s = Sensor()
        s.noise_std, s.seed = 0.01, seed
        return run_sensor(s, lambda t: 0.0, 0.001, 4000)[1][1:]

    a, b, c = noise(3), noise(3), noise(4)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.std(a) == pytest.approx(0.01, rel=0.05)


def test_sensor_rejects_negative_delay():
    s = Sensor()
    s.delay = -0.01
    with pytest.raises(ValueError, match="delay"):
        s.initialize(0.0)


def test_sensor_state_round_trip_reproduces_the_run():
    s = Sensor()
    s.delay, s.noise_std, s.sample_period = 0.03, 0.1, 0.01
    run_sensor(s, np.sin, 0.002, 50)
    saved = s.get_state()
    ys = []
    for _ in range(2):
        s.set_state(saved)
        out = []
        for k in range(50, 100):
            t = k * 0.002
            s.true_value = np.sin(t)
            s.update_outputs(t)
            out.append(s.measured_value)
            s.step(t, 0.002)
        ys.append(out)
    assert ys[0] == ys[1]


def test_scenario_holds_and_interpolates():
    sc = Scenario()
    sc.table = "0, 0, 5; 1, 2, 6; 1, 3, 7; 2, 3, 7"
    sc.interpolation = "linear, hold, hold, hold"
    sc.initialize(0.0)
    assert sc.values_at(0.5)[:2] == pytest.approx([1.0, 5.0])
    assert sc.values_at(1.0)[:2] == pytest.approx([3.0, 7.0])  # two rows at t=1: a jump
    assert sc.values_at(5.0)[:2] == pytest.approx([3.0, 7.0])  # held after the last row
    sc.step(0.0, 0.25)
    assert sc.signal_1 == pytest.approx(0.5)


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "empty"),
        ("0 1; x 2", "not a list of numbers"),
        ("1 0; 0 1", "must not decrease"),
        ("0 1 2 3 4 5", "at most time and 4 signals"),
    ],
)
def test_scenario_table_errors(text, message):
    with pytest.raises(ValueError, match=message):
        parse_table(text)


def test_scenario_reads_a_table_file(tmp_path):
    f = tmp_path / "table.csv"
    f.write_text("# time, signal_1\n0, 1\n2, 3\n")
    sc = Scenario()
    sc.table_file = str(f)
    sc.interpolation = "linear"
    sc.initialize(0.0)
    assert sc.signal_1 == 1.0
    assert sc.values_at(1.0)[0] == pytest.approx(2.0)


def test_scenario_missing_table_file_names_it(tmp_path):
    sc = Scenario()
    sc.table_file = str(tmp_path / "nope.csv")
    with pytest.raises(FileNotFoundError, match="nope.csv"):
        sc.initialize(0.0)


@pytest.mark.integration  # every model initialized: its designs take 15 s
def test_every_model_s_state_reads_back_as_data():
    """The FMU's state bytes (fmi2SetFMUstate, a state file's entries) are flexfmu.states' format:
    every model's own state, initialized and stepped, goes through it and back to the same bytes."""
    import contextlib

    from flexfmu import models, states

    for name in models.__all__:
        if name in ("DcpGateway", "UdpGateway"):  # they need a device or slave to initialize
            continue
        m = getattr(models, name)()
        m.initialize(0.0)
        with contextlib.suppress(ValueError):  # a sampled model steps at its own period only
            m.step(0.0, 0.002)
        data = states.dumps({"model": m.get_state()})
        back = states.loads(data)["model"]
        assert back.keys() == m.get_state().keys() and states.dumps({"model": back}) == data, name
