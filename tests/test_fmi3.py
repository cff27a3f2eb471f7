"""FMI 3.0 co-simulation FMUs (`flexfmu build --fmi 3`, flexfmu/packaging/runtime3.c): each passes
fmpy's validation, and stepped by fmpy in this process or by a plain C importer with no Python in
its environment, it gives the FMI 2.0 build's outputs bit for bit."""

from __future__ import annotations

import contextlib
import ctypes
import math
import re
import shutil
import subprocess
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import fmpy
import numpy as np
import pytest
from conftest import FEEDTHROUGH_DESCRIPTION, ORDINARY_ENV, TESTS
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu
from fmu_driver import INTERESTING, STEP_SIZE, UNDRIVEN, instance, real_inputs, real_outputs, step_and_read

from flexfmu import models
from flexfmu.packaging import builder

NAMES = [d.name for d in builder.find_definitions()]
STEP, STEPS = 0.01, 80  # past FilterBankSupervisor's decision at 1 s, stepped at 1/60 s
SETTERS = {"Float64": "setFloat64", "Int32": "setInt32", "Boolean": "setBoolean", "String": "setString"}


@contextlib.contextmanager
def instance3(
    fmu: Path, settings: dict[str, Any], event_mode: bool = False, log: Any = None
) -> Iterator[tuple[FMU3Slave, Any]]:
    """An initialized FMI 3.0 instance through fmpy's FMU3Slave, `settings` made in initialization
    mode; with `event_mode`, made with eventModeUsed and so left in Event Mode."""
    md = read_model_description(str(fmu))
    with tempfile.TemporaryDirectory(prefix="fmi3_") as folder:
        slave = FMU3Slave(
            guid=md.guid,
            unzipDirectory=extract(str(fmu), folder),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="probe",
        )
        slave.instantiate(eventModeUsed=event_mode, logMessage=log)
        try:
            slave.enterInitializationMode(startTime=0.0)
            variables = {v.name: v for v in md.modelVariables}
            for key, value in settings.items():
                getattr(slave, SETTERS[variables[key].type])([variables[key].valueReference], [value])
            slave.exitInitializationMode()
            yield slave, md
        finally:
            slave.terminate()
            slave.freeInstance()


def set_inputs3(slave: FMU3Slave, md: Any, t: float, step: float) -> None:
    """fmu_driver.step_and_read's inputs at t: Float64 inputs follow sin(7 t), Int32 inputs count
    the steps, Boolean inputs are true."""
    of = {kind: [v for v in md.modelVariables if v.causality == "input" and v.type == kind] for kind in SETTERS}
    undriven = UNDRIVEN.get(md.coSimulation.modelIdentifier, ())
    ins = [v.valueReference for v in of["Float64"] if v.name not in undriven]
    if of["Int32"]:
        slave.setInt32([v.valueReference for v in of["Int32"]], [round(t / step)] * len(of["Int32"]))
    if of["Boolean"]:
        slave.setBoolean([v.valueReference for v in of["Boolean"]], [True] * len(of["Boolean"]))
    if ins:
        slave.setFloat64(ins, [math.sin(7 * t)] * len(ins))


def float_outputs(md: Any) -> list[int]:
    return [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Float64"]


def step_and_read3(slave: FMU3Slave, md: Any, step: float, n: int) -> list[list[float]]:
    """fmu_driver.step_and_read for FMI 3.0: the Float64 outputs after each step."""
    outs = float_outputs(md)
    rows = []
    for k in range(n):
        set_inputs3(slave, md, k * step, step)
        slave.doStep(k * step, step)
        rows.append(list(slave.getFloat64(outs)) if outs else [])
    return rows


def step_and_read3_ticked(slave: FMU3Slave, md: Any, substeps: int, n: int) -> tuple[list[list[float]], float]:
    """step_and_read3 in event mode, as an FMI 3.0 importer with clocks steps it (the instance in the
    Event Mode that ends initialization): steps of a `substeps`-th of sample_clock's interval; at
    each tick the inputs are set in Event Mode (only then: they are clocked), the clock is set and
    the discrete states updated, and the steps between only advance time. The Float64 outputs at
    the start of each step, with that instant's inputs (at a tick: once updated), and the clock's
    interval, which fmi3GetIntervalDecimal gives."""
    (clock,) = [v.valueReference for v in md.modelVariables if v.type == "Clock"]
    intervals, qualifiers = (ctypes.c_double * 1)(), (ctypes.c_int * 1)()
    slave.getIntervalDecimal((ctypes.c_uint32 * 1)(clock), intervals, qualifiers)
    assert qualifiers[0] == 2  # fmi3IntervalChanged: known
    step, outs = intervals[0] / substeps, float_outputs(md)
    rows, t = [], 0.0
    for k in range(n):
        if k % substeps == 0:
            if k:
                slave.enterEventMode()
            set_inputs3(slave, md, t, step)
            slave.setClock([clock], [True])
            need_update, terminate, *_ = slave.updateDiscreteStates()
            assert not need_update and not terminate
            slave.enterStepMode()
        rows.append(list(slave.getFloat64(outs)) if outs else [])
        slave.doStep(t, step)
        t += step  # the instance's own time: a tick is at the end of its last step, to the bit
    return rows, intervals[0]


def read_and_step(slave: Any, md: Any, step: float, n: int) -> list[list[float]]:
    """An FMI 2.0 instance driven as step_and_read3_ticked reads: the inputs set at each step's
    start, the outputs read then (at a sample instant they follow its inputs), then the step; the
    time summed step by step."""
    outs = [v.valueReference for v in real_outputs(md)]
    undriven = UNDRIVEN.get(md.coSimulation.modelIdentifier, ())
    ins = [v.valueReference for v in real_inputs(md) if v.name not in undriven]
    ints = [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type == "Integer"]
    bools = [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type == "Boolean"]
    rows, t = [], 0.0
    for _ in range(n):
        if ints:
            slave.setInteger(ints, [round(t / step)] * len(ints))
        if bools:
            slave.setBoolean(bools, [True] * len(bools))
        if ins:
            slave.setReal(ins, [math.sin(7 * t)] * len(ins))
        rows.append(list(slave.getReal(outs)) if outs else [])
        slave.doStep(t, step)
        t += step
    return rows


def settings_of(name: str) -> dict[str, Any]:
    return dict(INTERESTING.get(name, {}))


@pytest.mark.parametrize("name", NAMES)
def test_an_fmi3_fmu_passes_fmpy_s_validation_and_steps_as_its_fmi2_build(project_fmus, fmi3_fmus, name):
    assert validate_fmu(str(fmi3_fmus[name])) == []
    step = STEP_SIZE.get(name, STEP)
    with instance3(fmi3_fmus[name], settings_of(name)) as (slave, md):
        assert md.fmiVersion == "3.0"
        three = step_and_read3(slave, md, step, STEPS)
    with instance(project_fmus[name], settings_of(name)) as (slave, md):
        two = step_and_read(slave, md, 0.0, step, STEPS)
    assert three == two and len(three) == STEPS  # bit for bit
    assert any(row != three[0] for row in three) or not three[0]  # the outputs move (or there are none)


def run_in_c3(
    importer: Path, fmu: Path, settings: dict[str, Any], step: float, prefix: Sequence[str] = (), **options: str
):
    md = read_model_description(str(fmu))
    variables = {v.name: v for v in md.modelVariables}
    outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Float64"]
    args = [f"@{k}={v}" for k, v in options.items()]
    for key, value in settings.items():
        v = variables[key]
        if v.type == "String":
            args.append(f"s{v.valueReference}={value}")
        elif v.type == "Float64":
            args.append(f"{v.valueReference}={value!r}")
    with tempfile.TemporaryDirectory(prefix="c_host3_") as unzipped:
        extract(str(fmu), unzipped)
        argv = [str(importer), unzipped, md.coSimulation.modelIdentifier, md.guid, repr(step), str(STEPS)]
        argv.append(",".join(str(v.valueReference) for v in outputs))
        return subprocess.run([*prefix, *argv, *args], env=ORDINARY_ENV, capture_output=True, text=True, timeout=120)


def rows_of(stdout: str) -> list[list[float]]:
    return [[float(x) for x in line.split(",")] for line in stdout.split()]


@pytest.mark.parametrize("name", NAMES)
def test_an_fmi3_fmu_runs_in_a_plain_c_host_as_in_fmpy(c_importer3, fmi3_fmus, name):
    """Started with an ordinary PATH (on which python3 is another installation), from a worker thread,
    its state saved and serialized after step 40 and the last 40 steps replayed from it."""
    settings = {k: v for k, v in settings_of(name).items() if isinstance(v, (float, str))}
    step = STEP_SIZE.get(name, STEP)
    saves = getattr(models, name).can_save_state  # the DcpGateway cannot: DCP has no PDU for it
    done = run_in_c3(c_importer3, fmi3_fmus[name], settings, step, thread="1", **({"state": "40"} if saves else {}))
    assert done.returncode == 0, done.stderr
    rows = rows_of(done.stdout)
    if saves:
        assert len(rows) == STEPS + 1 + STEPS - 40 and rows[STEPS + 1 :] == rows[41 : STEPS + 1]  # the replay
    else:
        assert (
            len(rows) == STEPS + 1
            and read_model_description(str(fmi3_fmus[name])).coSimulation.canGetAndSetFMUstate is False
        )
    with instance3(fmi3_fmus[name], settings) as (slave, md):
        outs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Float64"]
        expected = [[0.0, *slave.getFloat64(outs)]]
        for k in range(STEPS):
            slave.doStep(k * step, step)
            expected.append([(k + 1) * step, *slave.getFloat64(outs)])
    assert [row[1:] for row in rows[: STEPS + 1]] == [row[1:] for row in expected]


def test_a_model_error_in_an_fmi3_fmu_is_logged_and_the_step_returns_error(c_importer3, tmp_path):
    fmu = builder.build_fmus(out_dir=tmp_path, fmus_dir=TESTS / "fmus", fmi=3)[0]
    done = run_in_c3(c_importer3, fmu, {"fail_at": 0.05}, STEP)
    assert done.returncode == 7  # fmi3DoStep returned Error
    assert "[c_importer][3][logStatusError] c_importer: ValueError in fmi3DoStep at t=0.05 s: " in done.stderr
    assert "deliberate failure: 100% broken at t=0.05" in done.stderr


# The models that sample their inputs at the ticks of a clock (flexfmu.models: Model.sampled)
SAMPLED = {
    "AlgebraicMassIdentifier",
    "LeastSquaresMassIdentifier",
    "EspritIdentifier",
    "FilterBankSupervisor",
    "LqgController",
    "Supervisor",
    "TipController",
}
SUBSTEPS = 3  # steps per tick in event mode
PERIOD = {"AlgebraicMassIdentifier": 0.002, "LeastSquaresMassIdentifier": 0.002, "Supervisor": 1 / 60, **STEP_SIZE}


def test_the_sampled_fmi3_fmus_and_only_they_have_event_mode_and_one_input_clock(fmi3_fmus):
    for name, fmu in fmi3_fmus.items():
        md = read_model_description(str(fmu))
        clocks = [(v.name, v.causality) for v in md.modelVariables if v.type == "Clock"]
        sampled = name in SAMPLED
        assert (md.coSimulation.hasEventMode, clocks) == (sampled, [("sample_clock", "input")] * sampled), name


@pytest.mark.parametrize("name", sorted(SAMPLED))
def test_an_fmi3_fmu_with_its_clock_ticked_in_event_mode_steps_as_its_fmi2_build(project_fmus, fmi3_fmus, name):
    with instance3(fmi3_fmus[name], settings_of(name), event_mode=True) as (slave, md):
        three, period = step_and_read3_ticked(slave, md, SUBSTEPS, SUBSTEPS * STEPS)
        (clock,) = [v for v in md.modelVariables if v.type == "Clock"]
    with instance(project_fmus[name], settings_of(name)) as (slave, md):
        two = read_and_step(slave, md, period / SUBSTEPS, SUBSTEPS * STEPS)
    assert three == two  # bit for bit
    assert any(row != three[0] for row in three) or not three[0]
    if clock.intervalVariability == "constant":  # fmpy 0.3.32 does not read intervalDecimal
        xml = zipfile.ZipFile(fmi3_fmus[name]).read("modelDescription.xml").decode()
        assert float(re.search(r'name="sample_clock".*intervalDecimal="([^"]+)"', xml).group(1)) == period
    assert period == PERIOD[name]  # the model's rate


@pytest.mark.parametrize("name", sorted(SAMPLED))
def test_an_fmi3_fmu_ticked_in_event_mode_by_a_plain_c_host_steps_as_without(c_importer3, fmi3_fmus, name):
    """From a worker thread, its state serialized after step 40 and the rest replayed from it."""
    settings = {k: v for k, v in settings_of(name).items() if isinstance(v, (float, str))}
    fmu = fmi3_fmus[name]
    (clock,) = [v.valueReference for v in read_model_description(str(fmu)).modelVariables if v.type == "Clock"]
    step = PERIOD[name] / SUBSTEPS
    plain = run_in_c3(c_importer3, fmu, settings, step, thread="1", state="40")
    ticked = run_in_c3(c_importer3, fmu, settings, step, thread="1", state="40", clock=f"{clock}:{SUBSTEPS}")
    assert plain.returncode == 0 and ticked.returncode == 0, ticked.stderr
    rows = rows_of(ticked.stdout)
    assert rows == rows_of(plain.stdout) and len(rows) == STEPS + 1 + STEPS - 40
    assert rows[STEPS + 1 :] == rows[41 : STEPS + 1]  # the replay


def test_a_plain_c_host_that_ticks_a_clock_off_its_grid_gets_an_error_naming_the_tick(c_importer3, fmi3_fmus):
    fmu = fmi3_fmus["TipController"]
    (clock,) = [v.valueReference for v in read_model_description(str(fmu)).modelVariables if v.type == "Clock"]
    done = run_in_c3(c_importer3, fmu, {}, 0.002 / 3, clock=f"{clock}:2")  # every 2/3 of its period
    assert done.returncode == 11, done.stderr  # fmi3UpdateDiscreteStates returned Error
    assert "sample_clock ticks next at t=0.002 s (period 0.002 s), not at t=0.00133333333 s" in done.stderr


def test_fmpy_with_event_mode_and_no_clock_set_sees_the_clocked_outputs_stand_still(fmi3_fmus):
    """fmpy 0.3.32's simulate_fmu(use_event_mode=True) never sets a clock. With event mode the model
    samples at its clock's ticks only (FMI 3.0: clocked variables change at ticks in Event Mode), so
    its outputs keep their initial values, and a warning says why; without event mode the FMU ticks
    its clock itself."""
    fmu = str(fmi3_fmus["EspritIdentifier"])
    inputs = np.array(
        [(t, np.sin(7 * t)) for t in np.arange(0, 2.5, 0.01)], dtype=[("time", float), ("payload_position", float)]
    )
    messages: list[str] = []

    def log(env, status, category, message):
        messages.append(message.decode())

    plain = fmpy.simulate_fmu(fmu, stop_time=2.5, output_interval=1 / 60, input=inputs)
    ticked_never = fmpy.simulate_fmu(
        fmu, stop_time=2.5, output_interval=1 / 60, input=inputs, use_event_mode=True, logger=log
    )
    assert plain.dtype.names == ticked_never.dtype.names and len(plain) == len(ticked_never) > 140
    assert plain["updates"][-1] > 0 and set(ticked_never["updates"]) == {0}
    for key in set(plain.dtype.names) - {"time"}:
        assert np.all(ticked_never[key] == ticked_never[key][0]), key
    assert any("passed without a tick of sample_clock" in m for m in messages), messages


def _declared(fmu: Path) -> tuple[list[str], dict[int, list[int]], dict[int, list[int]]]:
    """(LogCategories' names, each output's clocks, each output's dependencies) from the XML."""
    root = ET.fromstring(zipfile.ZipFile(fmu).read("modelDescription.xml"))
    categories = [c.get("name") for c in root.iter("Category")]
    clocks = {
        int(v.get("valueReference")): [int(c) for c in v.get("clocks", "").split()]
        for v in root.find("ModelVariables")
        if v.get("causality") == "output"
    }
    dependencies = {
        int(o.get("valueReference")): [int(d) for d in (o.get("dependencies") or "").split()]
        for o in root.find("ModelStructure").iter("Output")
    }
    return categories, clocks, dependencies


@pytest.mark.parametrize("name", NAMES)
def test_an_fmi3_fmu_logs_in_its_declared_categories_and_honours_set_debug_logging(c_importer3, fmi3_fmus, name):
    """The C importer checks every message's category against the FMU's LogCategories, and that
    fmi3SetDebugLogging switches logStatusError off and on (FMI 3.0: with no categories declared,
    the category must be NULL)."""
    categories, _, _ = _declared(fmi3_fmus[name])
    settings = {k: v for k, v in settings_of(name).items() if isinstance(v, (float, str))}
    done = run_in_c3(c_importer3, fmi3_fmus[name], settings, STEP_SIZE.get(name, STEP), categories=",".join(categories))
    assert done.returncode == 0 and "RULE" not in done.stderr, done.stderr
    assert {"logStatusWarning", "logStatusError", "logInfo"} <= set(categories)
    assert "[c_importer][3][logStatusError] c_importer: a variable of type Float32 is not supported" in done.stderr


def test_every_clocked_output_depends_on_its_clock(fmi3_fmus):
    """FMI 3.0 lists all dependencies, also those of clocked variables on their clocks."""
    clocked = 0
    for name, fmu in fmi3_fmus.items():
        _, clocks, dependencies = _declared(fmu)
        for vr, own in clocks.items():
            assert set(own) <= set(dependencies[vr]), f"{name}: output {vr} depends on {dependencies[vr]}, clocks {own}"
            clocked += bool(own)
    assert clocked >= 30  # the sampled models' outputs (37 of them)


@pytest.mark.parametrize("name", sorted(SAMPLED))
@pytest.mark.parametrize("ticks", ["every third step", "never"])
def test_with_event_mode_clocked_outputs_change_only_at_ticks(c_importer3, fmi3_fmus, name, ticks):
    """Instantiated with eventModeUsed, ticked at every third step or never: no clocked output
    changes inside fmi3DoStep (the C importer fails a run where one does); never ticked, none changes
    at all, and a warning says why."""
    fmu = fmi3_fmus[name]
    md = read_model_description(str(fmu))
    (clock,) = [v.valueReference for v in md.modelVariables if v.type == "Clock"]
    _, clocks, _ = _declared(fmu)
    floats = {v.valueReference for v in md.modelVariables if v.type == "Float64"}
    frozen = [vr for vr, own in clocks.items() if own and vr in floats]
    settings = {k: v for k, v in settings_of(name).items() if isinstance(v, (float, str))}
    every = f"{clock}:{SUBSTEPS}" if ticks == "every third step" else f"{clock}:-1"
    done = run_in_c3(
        c_importer3, fmu, settings, PERIOD[name] / SUBSTEPS, clock=every, frozen=",".join(map(str, frozen))
    )
    assert frozen and done.returncode == 0 and "RULE" not in done.stderr, done.stderr[-2000:]
    rows = [row[1:] for row in rows_of(done.stdout)]
    if ticks == "never":
        assert all(row == rows[0] for row in rows) and "passed without a tick of sample_clock" in done.stderr


def refusal(fmu: Path, guid: str | None = None, **instantiate: Any) -> list[str]:
    """The messages an instantiation of `fmu` that fails logs (fmpy raises on its NULL)."""
    messages: list[str] = []
    md = read_model_description(str(fmu))
    identifier = md.coSimulation.modelIdentifier
    with tempfile.TemporaryDirectory() as folder:
        slave = FMU3Slave(
            guid=guid or md.guid,
            unzipDirectory=extract(str(fmu), folder),
            modelIdentifier=identifier,
            instanceName="instance",
        )

        def log(env, status, category, message):
            messages.append(message.decode())

        with pytest.raises(Exception, match="Failed to instantiate"):
            slave.instantiate(logMessage=log, **instantiate)
        slave.freeLibrary()
    return messages


def test_an_fmi3_fmu_of_an_unsampled_model_refuses_event_mode_with_a_reason(fmi3_fmus):
    assert refusal(fmi3_fmus["Sensor"], eventModeUsed=True) == [
        "instance: instantiation failed: this FMU has no event mode (hasEventMode is false: its model is not "
        "sampled): instantiate it with eventModeUsed false"
    ]


def test_an_fmi3_fmu_refuses_an_instantiation_token_not_its_own(fmi3_fmus):
    fmu = fmi3_fmus["TipController"]
    (message,) = refusal(fmu, guid="{00000000-0000-0000-0000-000000000000}")
    token = read_model_description(str(fmu)).guid
    assert message == (
        "instance: instantiation failed: instantiationToken '{00000000-0000-0000-0000-000000000000}' is not this "
        f"FMU's '{token}': give the instantiationToken of its modelDescription.xml (the FMU and its description "
        "differ)"
    )


def test_an_fmi3_fmu_in_event_mode_refuses_a_step_and_a_tick_off_its_clock(fmi3_fmus):
    messages: list[str] = []

    def log(env, status, category, message):
        messages.append(message.decode())

    with instance3(fmi3_fmus["TipController"], {}, event_mode=True, log=log) as (slave, md):
        (clock,) = [v.valueReference for v in md.modelVariables if v.type == "Clock"]
        with pytest.raises(Exception, match="fmi3DoStep failed"):
            slave.doStep(0.0, 0.001)  # initialization ended in Event Mode
        assert messages.pop() == "fmi3DoStep in Event Mode: call fmi3EnterStepMode first"
        with pytest.raises(Exception, match="fmi3EnterEventMode failed"):
            slave.enterEventMode()
        assert messages.pop().endswith(
            "fmi3EnterEventMode: the instance is in Event Mode already (initialization "
            "ends there): call fmi3EnterStepMode"
        )
        slave.setClock([clock], [True])
        slave.updateDiscreteStates()
        slave.enterStepMode()
        with pytest.raises(Exception, match="fmi3EnterStepMode failed"):
            slave.enterStepMode()
        assert messages.pop().endswith("fmi3EnterStepMode: the instance is not in Event Mode")
        for call in (lambda: slave.setClock([clock], [True]), slave.updateDiscreteStates):
            with pytest.raises(Exception, match="failed"):
                call()
        assert messages[-2:] == [
            "probe: fmi3SetClock: sample_clock is set in Event Mode only",
            "probe: fmi3UpdateDiscreteStates: the instance is not in Event Mode",
        ]
        slave.doStep(0.0, 0.001)
        slave.enterEventMode()
        with pytest.raises(Exception, match="fmi3SetClock failed"):
            slave.setClock([clock], [True])  # at t = 0.001 s, half-way to the next tick
    assert messages[-1].startswith(
        "probe: ValueError in fmi3SetClock (a tick of sample_clock) at t=0.001 s: sample_clock ticks next at t=0.002 s "
        "(period 0.002 s), not at t=0.001 s: set it at its ticks only"
    )


def test_fmpy_simulates_an_fmi3_fmu_with_its_defaults(fmi3_fmus):
    result = fmpy.simulate_fmu(str(fmi3_fmus["PendulumArm"]), stop_time=0.5, output=["pendulum_angle"])
    assert result["time"][-1] == pytest.approx(0.5) and len(result) > 10


SYSTEMS = TESTS.parent / "systems"
SOURCE = re.compile(r'source="\.\./\.\./build/fmus/(\w+)\.fmu"')
ADAPTIVE = "paper_a/adaptive_drop.ssd"


def system_with(tmp_path: Path, system: str, fmus: dict[str, dict[str, Path]], fmi3: set[str]) -> Path:
    """A copy of shipped `system` (with its folder's parameter files) whose FMUs named in `fmi3`
    are the FMI 3.0 builds and the others the FMI 2.0 ones."""
    folder = tmp_path / Path(system).parent.name
    shutil.copytree(SYSTEMS / Path(system).parent, folder, dirs_exist_ok=True)
    text = (SYSTEMS / system).read_text()

    def source(m: re.Match) -> str:
        return f'source="{fmus[3 if m.group(1) in fmi3 else 2][m.group(1)]}"'

    copy = folder / Path(system).name
    copy.write_text(SOURCE.sub(source, text))
    return copy


@pytest.mark.parametrize(
    "system, fmi3",
    [
        (
            "paper_b/experiment1.ssd",
            {
                "Trajectory",
                "MotorServo",
                "GravityArm",
                "IncrementalEncoder",
                "Sensor",
                "AlgebraicMassIdentifier",
                "LeastSquaresMassIdentifier",
            },
        ),
        ("paper_a/adaptive_drop.ssd", {"PendulumArm", "EspritIdentifier", "Supervisor"}),  # and FMI 2.0 ones
    ],
    ids=["every component FMI 3.0", "FMI 3.0 beside FMI 2.0"],
)
def test_our_master_runs_fmi3_fmus_in_a_system_as_their_fmi2_builds(tmp_path, project_fmus, fmi3_fmus, system, fmi3):
    from flexfmu import run_system

    fmus = {2: project_fmus, 3: fmi3_fmus}
    two = run_system(system_with(tmp_path / "two", system, fmus, set()), seed=1, stop_time=3.0)
    three = run_system(system_with(tmp_path / "three", system, fmus, fmi3), seed=1, stop_time=3.0)
    assert three.failure is None and set(three.signals) == set(two.signals) and len(three.time) == len(two.time)
    for name, values in two.signals.items():
        assert np.array_equal(three[name], values), name  # bit for bit
    assert fmi3 <= {
        SOURCE.search(line).group(1) for line in (SYSTEMS / system).read_text().splitlines() if SOURCE.search(line)
    }


def stepped(system: Path, component: str, step: str) -> Path:
    """`system` (a copy) with `component`'s fx:Stepping stepSize set to `step`."""
    text = system.read_text()
    head, _, tail = text.partition(f'<ssd:Component name="{component}"')
    tail = re.sub(r'stepSize="[^"]+"', f'stepSize="{step}"', tail, count=1)
    system.write_text(f'{head}<ssd:Component name="{component}"{tail}')
    return system


def test_our_master_ticks_each_sampled_fmi3_fmu_s_clock_once_per_sample_in_event_mode(
    tmp_path, project_fmus, fmi3_fmus, monkeypatch
):
    """The controller stepped at 1/120 s, half its sample period: its clock ticks every other step,
    and every signal is still the FMI 2.0 system's, which samples inside the steps."""
    from flexfmu import run_system
    from flexfmu.master.component3 import Fmu3Component

    ticks: list[str] = []  # each fmi3SetClock the master makes, by component
    updates: list[str] = []  # each instant's update (fmi3UpdateDiscreteStates until settled)
    make_ticker = Fmu3Component._make_ticker

    def counting_ticker(component):
        set_clocks, settle = make_ticker(component)

        def counted(ticking):
            ticks.extend([component.name] * bool(ticking))
            set_clocks(ticking)

        def settled():
            updates.append(component.name)
            settle()

        return counted, settled

    monkeypatch.setattr(Fmu3Component, "_make_ticker", counting_ticker)
    fmus, sampled = {2: project_fmus, 3: fmi3_fmus}, {"LqgController", "EspritIdentifier", "Supervisor"}
    two = run_system(stepped(system_with(tmp_path / "two", ADAPTIVE, fmus, set()), "controller", "1/120"), seed=1)
    assert ticks == []
    three = run_system(stepped(system_with(tmp_path / "three", ADAPTIVE, fmus, sampled), "controller", "1/120"), seed=1)
    assert three.failure is None and len(three.time) == len(two.time)
    samples = round(three.time[-1] * 60)  # at 0, 1/60, ... before the stop time
    assert {name: updates.count(name) for name in set(updates)} == dict.fromkeys(
        ("controller", "esprit", "supervisor"), samples
    )
    # and the clock set at the stop time too, where the last outputs are read in Event Mode
    assert {name: ticks.count(name) for name in set(ticks)} == dict.fromkeys(
        ("controller", "esprit", "supervisor"), samples + 1
    )
    for name, values in two.signals.items():
        assert np.array_equal(three[name], values), name


def test_our_master_refuses_a_step_that_a_clock_s_ticks_fall_inside(tmp_path, project_fmus, fmi3_fmus):
    from flexfmu import run_system

    system = system_with(tmp_path, ADAPTIVE, {2: project_fmus, 3: fmi3_fmus}, {"EspritIdentifier"})
    result = run_system(stepped(system, "esprit", "1/40"), stop_time=1.0, check=False)
    assert result.failure is not None and result.failure.component == "esprit" and len(result.time) <= 1
    assert result.failure.message == (
        f"its clock 'sample_clock' ticks every {1 / 60} s from 0 s and its step is 0.025 s: "
        "a tick would fall inside a step; give the component a step that divides both"
    )


def test_an_fmi3_component_that_fails_stops_the_run_with_its_message(tmp_path, project_fmus, fmi3_fmus):
    from flexfmu import run_system

    system = system_with(tmp_path, "paper_b/experiment1.ssd", {2: project_fmus, 3: fmi3_fmus}, {"Sensor"})
    result = run_system(system, parameters={"strain_gauge.sample_period": -1.0}, stop_time=0.1, check=False)
    assert result.failure is not None and result.failure.component == "strain_gauge"
    # its initialization fails where the FMI 2.0 build's does: the master's first read of its output,
    # in Initialization Mode, where the model's initialize runs
    assert result.failure.call == "fmi3GetFloat64 (in initialization mode)" and result.failure.status == "Error"
    assert "parameter 'sample_period' = -1.0: must be finite and >= 0" in result.failure.message


def test_an_fmi3_fmu_reset_runs_again_as_a_new_instance(fmi3_fmus):
    settings = settings_of("Sensor")
    with instance3(fmi3_fmus["Sensor"], settings) as (slave, md):
        first = step_and_read3(slave, md, STEP, 20)
        slave.reset()  # back to just after instantiation: the settings are made again
        slave.enterInitializationMode(startTime=0.0)
        variables = {v.name: v for v in md.modelVariables}
        for key, value in settings.items():
            getattr(slave, SETTERS[variables[key].type])([variables[key].valueReference], [value])
        slave.exitInitializationMode()
        again = step_and_read3(slave, md, STEP, 20)
        time_ref = variables["time"].valueReference
        assert slave.getFloat64([time_ref]) == [pytest.approx(20 * STEP)]  # time, the independent variable
    assert again == first and len({tuple(r) for r in first}) > 1


def test_our_small_c_fmi3_fmu_passes_fmpy_s_validation_and_counts_its_stair(feedthrough3):
    assert validate_fmu(str(feedthrough3)) == []
    result = fmpy.simulate_fmu(str(feedthrough3), stop_time=1.0, output_interval=0.05, output=["y", "steps"])
    assert list(result["steps"][::2]) == list(range(11))  # one step of the stair every 0.1 s


SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
SSC = "{http://ssp-standard.org/SSP1/SystemStructureCommon}"


def spliced(
    system: Path, fmu: Path, start: tuple[str, str], end: tuple[str, str], ports: tuple[str, str] = ("u", "y")
) -> Path:
    """`system` with the FMU `fmu` (its input and output `ports`) put into its connection from `start` to `end`."""
    from lxml import etree

    tree = etree.parse(str(system))
    elements = tree.find(f"{SSD}System/{SSD}Elements")
    splice = etree.SubElement(elements, f"{SSD}Component", name="splice", source=str(fmu))
    connectors = etree.SubElement(splice, f"{SSD}Connectors")
    for name, kind in zip(ports, ("input", "output")):
        etree.SubElement(etree.SubElement(connectors, f"{SSD}Connector", name=name, kind=kind), f"{SSC}Real")
    connections = tree.find(f"{SSD}System/{SSD}Connections")
    (old,) = [
        c
        for c in connections
        if (c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
        == (*start, *end)
    ]
    old.set("endElement", "splice")
    old.set("endConnector", ports[0])
    etree.SubElement(
        connections,
        f"{SSD}Connection",
        startElement="splice",
        startConnector=ports[1],
        endElement=end[0],
        endConnector=end[1],
    )
    copy = system.with_name("spliced.ssd")
    tree.write(str(copy), xml_declaration=True, encoding="UTF-8")
    return copy


def test_a_foreign_fmi3_fmu_spliced_into_a_connection_leaves_every_other_signal_bit_identical(
    tmp_path, project_fmus, feedthrough3
):
    from flexfmu import run_system

    plain = system_with(tmp_path, "paper_b/experiment1.ssd", {2: project_fmus}, set())
    with_splice = spliced(plain, feedthrough3, ("strain_gauge", "measured_value"), ("algebraic", "coupling_torque"))
    before = run_system(plain, seed=1, stop_time=2.0)
    after = run_system(with_splice, seed=1, stop_time=2.0)
    assert after.failure is None and set(after.signals) == set(before.signals) | {"splice.y", "splice.steps"}
    for name, values in before.signals.items():
        assert np.array_equal(after[name], values), name
    assert np.array_equal(after["splice.y"], before["strain_gauge.measured_value"])  # y = u, in the same tick
    assert after["splice.steps"][-1] == 20  # its stair: a time event every 0.1 s


def test_an_fmi3_fmu_still_initializing_when_another_fails_is_freed_without_an_illegal_terminate(
    tmp_path, project_fmus, feedthrough3, caplog
):
    from flexfmu import run_system

    plain = system_with(tmp_path, "paper_b/experiment1.ssd", {2: project_fmus}, set())
    with_splice = spliced(plain, feedthrough3, ("strain_gauge", "measured_value"), ("algebraic", "coupling_torque"))
    # the FMI 2.0 strain gauge fails in initialization, with the spliced FMI 3.0 FMU in initialization mode
    result = run_system(with_splice, parameters={"strain_gauge.sample_period": -1.0}, stop_time=0.1, check=False)
    assert result.failure is not None and result.failure.component == "strain_gauge"
    assert "illegal call sequence" not in caplog.text and "Terminate failed" not in caplog.text


@pytest.mark.parametrize(
    "clock, why",
    [
        (
            'causality="output" intervalVariability="triggered"',
            "clock 'tick' is an output clock of intervalVariability 'triggered': flexfmu ticks time-based "
            "periodic input clocks of constant or fixed interval, in event mode only",
        ),
        (
            'causality="input" intervalVariability="changing"',
            "clock 'tick' is an input clock of intervalVariability 'changing'",
        ),
    ],
    ids=["output clock", "changing clock"],
)
def test_a_system_with_an_fmi3_fmu_whose_clocks_we_cannot_tick_is_refused_naming_the_clock(
    tmp_path, project_fmus, feedthrough3, clock, why
):
    from flexfmu import run_system
    from flexfmu.importer.errors import InputError

    fmu = tmp_path / "Fmi3Clocked.fmu"
    description = FEEDTHROUGH_DESCRIPTION.replace(
        'canHandleVariableCommunicationStepSize="true"/>',
        'canHandleVariableCommunicationStepSize="true" hasEventMode="true"/>',
    ).replace(
        "  </ModelVariables>",
        f'    <Clock name="tick" valueReference="5" variability="discrete" {clock}/>\n  </ModelVariables>',
    )
    with zipfile.ZipFile(feedthrough3) as src, zipfile.ZipFile(fmu, "w") as dst:
        for item in src.infolist():
            dst.writestr(item, description if item.filename == "modelDescription.xml" else src.read(item))
    plain = system_with(tmp_path, "paper_b/experiment1.ssd", {2: project_fmus}, set())
    with pytest.raises(InputError) as refused:
        run_system(spliced(plain, fmu, ("strain_gauge", "measured_value"), ("algebraic", "coupling_torque")))
    assert "Component 'splice'" in str(refused.value) and why in str(refused.value)


def test_a_system_of_fmi3_components_with_bound_values_exports_and_runs_as_itself(tmp_path, project_fmus, fmi3_fmus):
    """Issue 44: export failed for an FMI 3.0 component with an .ssv binding ("modelDescription.xml
    has no variables ['delay', ...]"): the copies' start values are now written into FMI 3.0
    descriptions too, with a new instantiationToken, and the archive runs as the system does."""
    from flexfmu import run_system
    from flexfmu.ssp.export import export_ssp

    every = {
        SOURCE.search(line).group(1) for line in (SYSTEMS / ADAPTIVE).read_text().splitlines() if SOURCE.search(line)
    }
    system = system_with(tmp_path / "three", ADAPTIVE, {2: project_fmus, 3: fmi3_fmus}, every)
    archive = export_ssp(system, tmp_path / "adaptive3.ssp")
    direct = run_system(system, seed=1, stop_time=3.0)
    exported = run_system(archive, seed=1, stop_time=3.0)
    assert direct.failure is None and exported.failure is None
    for name, values in direct.signals.items():
        assert np.array_equal(exported[name], values), name
