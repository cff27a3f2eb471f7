"""The master on real FMUs: multi-rate sampling, ordering, initialization, events, seeds, failures."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from flexfmu import load_system, run_system
from flexfmu.cli import main
from flexfmu.master import component as component_module
from flexfmu.master.errors import ComponentFailure
from flexfmu.ssp import ssd_writer as ssd

RAMP = {"table": "0 0; 10 10", "interpolation": "linear"}


def ramp_into_sensor(tmp_path: Path, fmus: dict, ramp_step: str, sensor_step: str, **sensor: object) -> Path:
    return ssd.write(
        tmp_path / "multirate.ssd",
        [
            ssd.component("ramp", fmus["Scenario"], ramp_step, **RAMP),
            ssd.component("sensor", fmus["Sensor"], sensor_step, **sensor),
        ],
        ["ramp.signal_1->sensor.true_value"],
    )


def test_60_hz_component_fed_by_a_500_hz_one_holds_exact_samples(tmp_path, project_fmus):
    r = run_system(ramp_into_sensor(tmp_path, project_fmus, "0.002", "1/60"), stop_time=0.5)
    t, y = r.time, r["sensor.measured_value"]
    # the sensor takes the ramp at its own instants k/60; the ramp holds its 500 Hz samples
    instant = np.floor(t * 60 + 1e-9) / 60
    expected = np.floor(instant * 500 + 1e-9) / 500
    np.testing.assert_allclose(y, expected, atol=1e-12)
    changes = t[1:][np.diff(y) != 0]
    np.testing.assert_allclose(changes, np.arange(1, len(changes) + 1) / 60, atol=1e-12)
    assert len(changes) == 30


def test_500_hz_component_fed_by_a_60_hz_one_sees_held_values(tmp_path, project_fmus):
    r = run_system(ramp_into_sensor(tmp_path, project_fmus, "1/60", "0.002"), stop_time=0.5)
    t, y = r.time, r["sensor.measured_value"]
    # at its own instants j/500 the sensor reads the ramp's latest 60 Hz value, and holds it between
    own_instant = np.floor(t * 500 + 1e-9) / 500
    np.testing.assert_allclose(y, np.floor(own_instant * 60 + 1e-9) / 60, atol=1e-12)
    on_500_grid = np.isclose(t * 500, np.round(t * 500), atol=1e-6)
    on_60_grid = np.isclose(t * 60, np.round(t * 60), atol=1e-6)
    assert np.all(on_500_grid | on_60_grid)  # recorded exactly at the instants where something steps
    assert str(load_system(tmp_path / "multirate.ssd").base_step) == "1/1500"


def chain(tmp_path: Path, fmus: dict, algorithm: str) -> Path:
    # declared downstream first: the order must come from the feedthrough graph, not the file
    return ssd.write(
        tmp_path / f"chain_{algorithm}.ssd",
        [
            ssd.component("second", fmus["Sensor"], "0.01"),
            ssd.component("first", fmus["Sensor"], "0.01"),
            ssd.component("ramp", fmus["Scenario"], "0.01", **RAMP),
        ],
        ["ramp.signal_1->first.true_value", "first.measured_value->second.true_value"],
        system_annotations=f'<fx:Master algorithm="{algorithm}"/>',
    )


def test_gauss_seidel_passes_feedthrough_values_within_the_tick(tmp_path, project_fmus):
    r = run_system(chain(tmp_path, project_fmus, "gauss-seidel"), stop_time=0.2)
    np.testing.assert_allclose(r["second.measured_value"], r["ramp.signal_1"], atol=1e-12)


def test_jacobi_passes_feedthrough_values_a_tick_late(tmp_path, project_fmus):
    r = run_system(chain(tmp_path, project_fmus, "jacobi"), stop_time=0.2)
    ramp, first, second = r["ramp.signal_1"], r["first.measured_value"], r["second.measured_value"]
    np.testing.assert_allclose(first[1:], ramp[:-1], atol=1e-12)
    np.testing.assert_allclose(second[2:], ramp[:-2], atol=1e-12)


def test_initial_outputs_reach_inputs_before_the_first_step(tmp_path, project_fmus):
    path = ssd.write(
        tmp_path / "init.ssd",
        [
            ssd.component("level", project_fmus["Scenario"], "0.01", table="0 5"),
            ssd.component("sensor", project_fmus["Sensor"], "0.01", delay=0.1),
        ],
        ["level.signal_1->sensor.true_value"],
    )
    r = run_system(path, stop_time=0.05)
    # before its first delayed sample arrives the sensor shows its initial input: 5, not 0
    assert np.all(r["sensor.measured_value"] == 5.0)


def test_events_write_unconnected_inputs_at_step_start(tmp_path, project_fmus):
    path = ssd.write(
        tmp_path / "events.ssd",
        [ssd.component("sensor", project_fmus["Sensor"], "0.002")],
        system_annotations='<fx:Events><fx:Set time="0.25" variable="sensor.true_value" value="2"/></fx:Events>',
    )
    r = run_system(path, stop_time=0.5)
    t, y = r.time, r["sensor.measured_value"]
    assert t[np.argmax(y == 2.0)] == pytest.approx(0.25, abs=1e-12)
    assert np.all(y[t < 0.25 - 1e-9] == 0.0)


def noisy_pair(tmp_path: Path, fmus: dict) -> Path:
    return ssd.write(
        tmp_path / "noise.ssd",
        [
            ssd.component("a", fmus["Sensor"], "0.01", noise_std=1.0),
            ssd.component("b", fmus["Sensor"], "0.01", noise_std=1.0),
        ],
    )


def test_seed_gives_reproducible_and_distinct_noise(tmp_path, project_fmus):
    path = noisy_pair(tmp_path, project_fmus)
    one, again, other = (run_system(path, stop_time=0.3, seed=s) for s in (11, 11, 12))
    assert np.array_equal(one["a.measured_value"], again["a.measured_value"])
    assert not np.array_equal(one["a.measured_value"], other["a.measured_value"])
    assert not np.array_equal(one["a.measured_value"], one["b.measured_value"])


def test_explicit_setting_wins_over_the_seed(tmp_path, project_fmus):
    path = noisy_pair(tmp_path, project_fmus)
    desc = load_system(path, seed=11, parameters={"a.seed": 5, "b.seed": "5"})
    assert desc.components["a"].parameters["seed"] == desc.components["b"].parameters["seed"] == 5


def test_outputs_selects_the_recorded_signals_and_csv_matches(tmp_path, project_fmus):
    csv = tmp_path / "out.csv"
    r = run_system(
        ramp_into_sensor(tmp_path, project_fmus, "0.01", "0.01"),
        stop_time=0.1,
        outputs=["sensor.measured_value"],
        csv=csv,
    )
    assert list(r.signals) == ["sensor.measured_value"]
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert csv.read_text().splitlines()[0] == "time,sensor.measured_value"
    np.testing.assert_array_equal(data[:, 0], r.time)
    np.testing.assert_array_equal(data[:, 1], r["sensor.measured_value"])


def faulty_system(tmp_path: Path, fmus: dict, test_fmus: dict, **faulty: object) -> Path:
    return ssd.write(
        tmp_path / "faulty.ssd",
        [
            ssd.component("ramp", fmus["Scenario"], "0.01", **RAMP),
            ssd.component("faulty", test_fmus["Faulty"], "0.01", **faulty),
        ],
        ["ramp.signal_1->faulty.u"],
        stop=2.0,
    )


@pytest.fixture
def released(monkeypatch):
    """Names of the components whose instances were released."""
    names: list[str] = []
    original = component_module.Component.release

    def release(self):
        names.append(self.name)
        original(self)

    monkeypatch.setattr(component_module.Component, "release", release)
    return names


def test_component_raising_mid_run_exits_1_and_keeps_every_row(tmp_path, project_fmus, test_fmus, released, capsys):
    path = faulty_system(tmp_path, project_fmus, test_fmus, fail_at=0.5)
    csv = tmp_path / "rows.csv"
    assert main(["run", str(path), "--output", str(csv)]) == 1
    assert "FAILED: component 'faulty' failed in fmi2DoStep at t=0.5 s with status Error" in capsys.readouterr().err
    lines = csv.read_text().splitlines()
    assert lines[-1].startswith("# FAILED at t=0.5 s")
    assert "ValueError" in lines[-1] and "100% broken" in lines[-1]
    data = np.loadtxt(csv, delimiter=",", skiprows=1, comments="#")
    np.testing.assert_allclose(data[:, 0], np.arange(51) * 0.01, atol=1e-12)  # every row up to t = 0.5
    assert sorted(released) == ["faulty", "ramp"]


def test_failure_is_raised_with_the_partial_result(tmp_path, project_fmus, test_fmus):
    with pytest.raises(ComponentFailure) as info:
        run_system(faulty_system(tmp_path, project_fmus, test_fmus, fail_at=0.3))
    failure = info.value
    assert (failure.component, failure.call, failure.status) == ("faulty", "fmi2DoStep", "Error")
    assert failure.time == pytest.approx(0.3)
    assert failure.result.time[-1] == pytest.approx(0.3)


def test_exception_in_initialization_is_error_and_the_instance_is_freed(tmp_path, project_fmus, test_fmus, monkeypatch):
    """pythonfmu reports every exception of Python code as Fatal (the instance may then not even be
    freed); the runtime returns and logs it as Error: the model's exception left the instance
    intact, and the master frees it."""
    from fmpy.fmi2 import FMU2Slave

    freed = []
    original = FMU2Slave.freeInstance
    monkeypatch.setattr(FMU2Slave, "freeInstance", lambda self: (freed.append(self.instanceName), original(self)))
    r = run_system(faulty_system(tmp_path, project_fmus, test_fmus, fail_initialize=True), check=False)
    assert (r.failure.component, r.failure.status) == ("faulty", "Error")
    assert r.failure.call.startswith("fmi2")
    assert "ValueError in initialize at t=0 s: deliberate failure in initialization" in r.failure.message
    assert sorted(freed) == ["faulty", "ramp"]


def test_nan_at_a_connection_names_the_producer(tmp_path, project_fmus, test_fmus):
    r = run_system(faulty_system(tmp_path, project_fmus, test_fmus, nan_at=0.2), check=False)
    assert (r.failure.component, r.failure.status) == ("faulty", "NaN/Inf")
    assert "output 'y' is nan" in r.failure.message
    assert np.all(np.isfinite(r["faulty.y"]))


def test_ssp_archive_runs_like_its_ssd(tmp_path, project_fmus):
    demo = Path(__file__).parent.parent / "systems" / "demo"
    archive = tmp_path / "demo.ssp"
    text = (demo / "sensor_chain.ssd").read_text().replace("../../build/fmus/", "resources/")
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr("SystemStructure.ssd", text)
        z.write(demo / "vision.ssv", "vision.ssv")
        for name in ("Scenario", "Sensor"):
            z.write(project_fmus[name], f"resources/{name}.fmu")
    a = run_system(archive, stop_time=1.0)
    b = run_system(demo / "sensor_chain.ssd", stop_time=1.0)
    for name in b.signals:
        np.testing.assert_array_equal(a[name], b[name])


def test_missing_project_fmu_is_built_before_the_run(tmp_path, project_fmus, monkeypatch):
    from flexfmu.packaging import builder

    out = tmp_path / "fmus"
    monkeypatch.setattr(builder, "DEFAULT_OUT", out)
    path = ssd.write(tmp_path / "needs_build.ssd", [ssd.component("s", out / "Sensor.fmu", "0.01")])
    assert not (out / "Sensor.fmu").exists()
    r = run_system(path, stop_time=0.05)
    assert (out / "Sensor.fmu").is_file() and len(r.time) == 6
    shutil.rmtree(out)


def test_second_run_in_one_process_can_import_what_the_first_did_not(tmp_path, project_fmus):
    """An FMU's lazily imported module must still be found in a later run of the same process (the
    ESPRIT identifier imports its algorithm at its first update, 2 s into a run)."""
    system = Path(__file__).parent.parent / "systems" / "paper_a" / "adaptive_drop.ssd"
    run_system(system, stop_time=0.1)
    r = run_system(system, stop_time=2.5, outputs=["esprit.updates"])
    assert r["esprit.updates"][-1] >= 1


def test_memory_observer_packs_rows_into_float_blocks():
    """Rows are kept as float64 blocks of MemoryObserver.BLOCK rows (8 bytes a value), not as
    Python objects, and come back whole and in order across block boundaries."""
    from flexfmu.master.observers import MemoryObserver

    memory = MemoryObserver()
    memory.setup(["a.x", "b.flag"])
    n = 2 * MemoryObserver.BLOCK + 5
    for k in range(n):
        memory.step_complete(k * 0.5, [float(k), k % 2 == 0])
    assert len(memory._rows) == 5 and [b.dtype for b in memory._blocks] == ["float64"] * 2
    time, signals = memory.arrays()
    np.testing.assert_array_equal(time, np.arange(n) * 0.5)
    np.testing.assert_array_equal(signals["a.x"], np.arange(n, dtype=float))
    np.testing.assert_array_equal(signals["b.flag"], (np.arange(n) % 2 == 0).astype(float))
    empty = MemoryObserver()
    empty.setup(["a.x"])
    assert empty.arrays()[0].shape == (0,) and empty.arrays()[1]["a.x"].shape == (0,)


@pytest.mark.parametrize("reserved", [2 * 1024 + 5, 2 * 1024 + 500, 1500])  # exact, more, fewer than recorded
def test_memory_observer_records_into_its_reservation_and_overflows_into_blocks(reserved):
    """The rows a run can record at most are reserved in one array (no join, no second copy at the
    end); a run that records more than reserved goes on in blocks, losing nothing."""
    from flexfmu.master.observers import MemoryObserver

    memory = MemoryObserver()
    memory.setup(["a.x"])
    memory.reserve(reserved)
    n = 2 * MemoryObserver.BLOCK + 5
    for k in range(n):
        memory.step_complete(k * 0.5, [float(-k)])
    time, signals = memory.arrays()
    np.testing.assert_array_equal(time, np.arange(n) * 0.5)
    np.testing.assert_array_equal(signals["a.x"], -np.arange(n, dtype=float))
    if reserved >= n:
        assert signals["a.x"].base is memory._data.base or signals["a.x"].base is memory._data


def test_cli_run_to_a_file_keeps_no_rows_in_memory(tmp_path, project_fmus, monkeypatch):
    """`flexfmu run --output` streams rows to the file: no MemoryObserver records them (memory stays
    flat however long the run); the summary it prints is gathered on the way."""
    from flexfmu.cli import main
    from flexfmu.master import observers

    recorded = []
    monkeypatch.setattr(observers.MemoryObserver, "step_complete", lambda self, t, v: recorded.append(t))
    csv = tmp_path / "out.csv"
    system = Path(__file__).parent.parent / "systems" / "paper_b" / "experiment1.ssd"
    assert main(["run", str(system), "--stop-time", "1.3", "--output", str(csv)]) == 0
    assert recorded == []
    rows = [line for line in csv.read_text().splitlines()[1:]]
    assert len(rows) == 651 and rows[-1].startswith("1.3,")
