"""The master's algorithm, execution and failure handling on in-memory components
(flexfmu.master.fake): no FMU is built, so these run in milliseconds."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from flexfmu.importer.errors import InputError
from flexfmu.importer.system import ConnectionSpec, Event, SystemDescription
from flexfmu.master.errors import ComponentFailure
from flexfmu.master.fake import FakeModel, fakes
from flexfmu.master.run import execute


def _clock() -> FakeModel:
    """y = the time at the end of its last step: no direct feedthrough."""
    return FakeModel(outputs={"y": 0.0}, step=lambda v, t, h: v.update(y=t + h))


def _gain() -> FakeModel:
    """y = k u, with direct feedthrough: y follows u as soon as u is set."""
    return FakeModel(
        inputs={"u": 0.0},
        outputs={"y": 0.0},
        parameters={"k": 2.0},
        feedthrough={"y": ("u",)},
        output=lambda v: v.update(y=v["k"] * v["u"]),
    )


def _system(
    models: dict[str, FakeModel],
    steps: dict[str, Fraction],
    connections,
    stop: float = 1.0,
    events=(),
    base: Fraction | None = None,
) -> SystemDescription:
    components = {n: m.spec(n, steps[n]) for n, m in models.items()}
    return SystemDescription(
        path=Path("fake.ssd"),
        name="fake",
        start_time=0.0,
        stop_time=stop,
        base_step=base or min(steps.values()),
        components=components,
        connections=[ConnectionSpec(**dict(zip(("source", "target", "factor", "offset"), c))) for c in connections],
        events=list(events),
    )


def test_a_feedthrough_component_sees_its_source_of_the_same_tick():
    models = {"clock": _clock(), "gain": _gain()}
    desc = _system(models, {"clock": Fraction(1, 10), "gain": Fraction(1, 10)}, [(("clock", "y"), ("gain", "u"))])
    result = execute(desc, component_factory=fakes(models))
    np.testing.assert_allclose(result["clock.y"], result.time)  # t + h after the step that ends at t
    np.testing.assert_allclose(result["gain.y"], 2 * result["clock.y"])
    assert len(result.time) == 11


def test_each_component_steps_at_its_own_rate_on_the_shared_grid():
    models = {"fast": _clock(), "slow": _clock()}
    factory = fakes(models)
    desc = _system(models, {"fast": Fraction(1, 100), "slow": Fraction(1, 20)}, [], stop=0.5)
    result = execute(desc, component_factory=factory)
    steps = {n: [c for c in f.calls if c.startswith("step")] for n, f in factory.made.items()}
    assert (len(steps["fast"]), len(steps["slow"])) == (50, 10)
    assert steps["slow"][1] == "step 0.05 0.05"
    # between its communication points, its output holds the value of the last one, t = 0.05
    held = result["slow.y"][(result.time > 0.051) & (result.time < 0.099)]
    np.testing.assert_allclose(held, 0.05)
    assert len(held) == 4


def test_a_scenario_event_writes_at_step_start():
    models = {"clock": _clock(), "gain": _gain()}
    desc = _system(
        models,
        {"clock": Fraction(1, 10), "gain": Fraction(1, 10)},
        [(("clock", "y"), ("gain", "u"))],
        events=[Event(time=0.5, target=("gain", "k"), value=3.0)],
    )
    result = execute(desc, component_factory=fakes(models))
    k = result["gain.y"] / np.where(result["clock.y"] == 0, 1, result["clock.y"])
    assert np.allclose(k[(result.time > 0.05) & (result.time < 0.45)], 2.0)
    assert np.allclose(k[result.time > 0.55], 3.0)


def test_a_failing_component_stops_the_run_keeps_the_rows_and_releases_everyone(tmp_path):
    models = {"clock": _clock(), "gain": _gain()}
    models["gain"].fail_at = 0.5
    factory = fakes(models)
    desc = _system(models, {"clock": Fraction(1, 10), "gain": Fraction(1, 10)}, [(("clock", "y"), ("gain", "u"))])
    csv = tmp_path / "run.csv"
    result = execute(desc, component_factory=factory, check=False, csv=csv)
    assert isinstance(result.failure, ComponentFailure) and result.failure.component == "gain"
    assert result.time[-1] == pytest.approx(0.5)  # the row of t = 0.5 is recorded, then its step fails
    assert all(f.released for f in factory.made.values())
    lines = csv.read_text().splitlines()
    assert lines[-1].startswith("# FAILED") and len(lines) == 1 + 6 + 1
    with pytest.raises(ComponentFailure, match="the fake fails here"):
        execute(desc, component_factory=fakes(models))


def test_outputs_that_are_no_outputs_are_refused_before_anything_is_instantiated():
    from flexfmu.importer.errors import InputError

    models = {"clock": _clock()}
    factory = fakes(models)
    with pytest.raises(InputError, match="not outputs of the system: clock.nope"):
        execute(_system(models, {"clock": Fraction(1, 10)}, []), outputs=["clock.nope"], component_factory=factory)
    assert factory.made == {}


def test_a_generic_sensor_output_takes_the_unit_of_what_it_measures():
    """An output with no unit, of a component whose one input is fed unscaled from an output with a
    unit, is recorded in that unit: a Sensor measuring a torque reads N.m on the plot's axis."""
    models = {"arm": FakeModel(outputs={"torque": 0.0}, units={"torque": "N.m"}), "gauge": _gain(), "plain": _clock()}
    connections = [(("arm", "torque"), ("gauge", "u"))]
    result = execute(
        _system(models, dict.fromkeys(models, Fraction(1, 10)), connections), component_factory=fakes(models)
    )
    assert result.units == {"arm.torque": "N.m", "gauge.y": "N.m", "plain.y": ""}
    scaled = _system(models, dict.fromkeys(models, Fraction(1, 10)), [(("arm", "torque"), ("gauge", "u"), 2.0)])
    assert execute(scaled, component_factory=fakes(models)).units["gauge.y"] == ""  # a scaled feed: no unit claimed


def test_a_signal_stops_the_execution_at_the_next_tick_with_every_row_and_component_kept():
    """The signal handler tells the running execution (its stop()); the loop stops at the next tick
    boundary, never inside a step: the step that was running when it came finishes, every component
    is released, and RunInterrupted carries the rows up to there."""
    import os
    import signal

    from flexfmu.master.interrupt import RunInterrupted

    def step(values, t, h):
        values.update(y=t + h)
        if abs(t - 0.5) < 1e-9:  # the signal arrives inside this step
            os.kill(os.getpid(), signal.SIGTERM)

    models = {"clock": FakeModel(outputs={"y": 0.0}, step=step)}
    factory = fakes(models)
    with pytest.raises(RunInterrupted) as stopped:
        execute(_system(models, {"clock": Fraction(1, 10)}, []), component_factory=factory)
    assert stopped.value.signum == signal.SIGTERM and stopped.value.time == pytest.approx(0.6)
    np.testing.assert_allclose(stopped.value.result.time, [0.0, 0.1, 0.2, 0.3, 0.4, 0.5])
    made = factory.made["clock"]
    assert made.calls[-2:] == ["step 0.5 0.1", "release"] and made.released
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL  # the handlers are given back


def test_an_fmu_is_unzipped_once_per_version_into_a_folder_that_close_removes(tmp_path):
    """Extractions: the same file twice is one folder; a changed file is unzipped anew; close()
    removes them all."""
    import os
    import zipfile

    from flexfmu.master.extractions import Extractions

    fmu = tmp_path / "A.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", "<fmiModelDescription/>")
    own = Extractions()
    first = own(fmu)
    assert (first / "modelDescription.xml").is_file() and own(fmu) == first
    os.utime(fmu, ns=(0, 10**9))  # another version of the file
    second = own(fmu)
    assert second != first and (second / "modelDescription.xml").is_file()
    own.close()
    assert not first.exists() and not second.exists()


def test_a_mistyped_signal_is_answered_with_the_nearest_names():
    models = {"clock": _clock(), "gain": _gain()}
    desc = _system(models, {"clock": Fraction(1, 10), "gain": Fraction(1, 10)}, [(("clock", "y"), ("gain", "u"))])
    with pytest.raises(InputError, match=r"not outputs of the system: gain\.yy\. Fix: did you mean gain\.y\?"):
        execute(desc, outputs=["gain.yy"], component_factory=fakes(models))


def test_a_fifo_given_as_a_system_or_as_an_fmu_is_no_regular_file(tmp_path):
    """A FIFO would block the read forever (issue 44): refused by its kind, before any read."""
    import os

    from flexfmu import load_system
    from flexfmu.ssp import ssd_writer

    fifo = tmp_path / "fifo.ssd"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="is not a regular file"):
        load_system(fifo)
    os.mkfifo(tmp_path / "pipe.fmu")
    system = ssd_writer.write(tmp_path / "s.ssd", [ssd_writer.component("s", tmp_path / "pipe.fmu", "0.01")])
    with pytest.raises(InputError, match=r"pipe\.fmu is not a regular file"):
        load_system(system)
