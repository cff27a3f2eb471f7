"""The FMU build: standard-clean, complete model descriptions, incremental, self-contained,
complete state, visible errors, no cross-talk between FMUs in one process."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from fmu_driver import INTERESTING, STEP_SIZE, instance, step_and_read

from flexfmu import models
from flexfmu.packaging import builder

pytestmark = pytest.mark.integration  # every test here builds FMUs

DEFINITIONS = [d.name for d in builder.find_definitions()]


@pytest.mark.parametrize("name", DEFINITIONS)
def test_every_fmu_passes_fmpy_validate(project_fmus, name):
    assert validate_fmu(str(project_fmus[name])) == []


@pytest.mark.parametrize("name", DEFINITIONS)
def test_model_description_declares_units_descriptions_and_dependencies(project_fmus, name):
    md = read_model_description(str(project_fmus[name]))
    assert md.description
    assert all(v.description for v in md.modelVariables)
    declared = builder._model_class(next(d for d in builder.find_definitions() if d.name == name)).variables
    by_name = {v.name: v for v in md.modelVariables}
    for var in declared:
        assert (by_name[var.name].unit or "") == (var.unit if var.start.__class__ is float else "")
    outputs = {u.variable.name: u for u in md.outputs}
    initial = {u.variable.name: u for u in md.initialUnknowns}
    for var in declared:
        if var.causality == "output":
            assert sorted(d.name for d in outputs[var.name].dependencies) == sorted(var.depends_on)
            assert var.name in initial


def test_sensor_declares_its_feedthrough_and_units(project_fmus):
    md = read_model_description(str(project_fmus["Sensor"]))
    out = {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs}
    assert out == {"measured_value": ["true_value"]}
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["delay"] == "s" and units["sample_period"] == "s"
    assert {u.name for u in md.unitDefinitions} == {"s"}


def test_build_is_incremental(tmp_path):
    fmus = tmp_path / "fmus"
    shutil.copytree(builder.DEFAULT_FMUS, fmus)
    out = tmp_path / "out"
    messages: list[str] = []
    builder.build_fmus(["Sensor"], out_dir=out, fmus_dir=fmus, progress=messages.append)
    fmu = out / "Sensor.fmu"
    stamp = fmu.stat().st_mtime_ns
    builder.build_fmus(["sensor"], out_dir=out, fmus_dir=fmus, progress=messages.append)
    assert fmu.stat().st_mtime_ns == stamp
    assert messages[-1].startswith("Sensor: up to date")
    (fmus / "sensor.py").write_text((fmus / "sensor.py").read_text() + "\n# changed\n")
    builder.build_fmus(["Sensor"], out_dir=out, fmus_dir=fmus, progress=messages.append)
    assert messages[-1].startswith("Sensor: wrote")
    with zipfile.ZipFile(fmu) as z:
        key = json.loads(z.read("resources/flexfmu_build.json"))["key"]
    assert key == builder.build_key(builder.select(builder.find_definitions(fmus), ["Sensor"])[0])


def test_unknown_definition_is_named_in_the_error():
    with pytest.raises(builder.BuildError, match="no FMU definition named Nope; known: AlgebraicMassIdentifier, "):
        builder.build_fmus(["Nope"])


BLOCK_FLEXFMU = """
import sys, importlib.abc
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "flexfmu" or name.startswith("flexfmu."):
            raise ImportError("flexfmu is blocked in this process")
sys.meta_path.insert(0, Block())
"""


def test_fmu_runs_where_flexfmu_is_not_importable(project_fmus):
    script = BLOCK_FLEXFMU + textwrap.dedent(f"""
        from fmpy import simulate_fmu
        r = simulate_fmu({str(project_fmus["Sensor"])!r}, stop_time=0.1, step_size=0.01,
                         start_values={{'true_value': 1.234, 'quantization': 0.1}})
        print(r['measured_value'][-1])
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert float(out.stdout) == pytest.approx(1.2)
    with zipfile.ZipFile(project_fmus["Sensor"]) as z:
        sources = [z.read(n).decode() for n in z.namelist() if n.endswith(".py") and "flexfmu_" in n]
    assert sources and not any("from flexfmu " in s or "import flexfmu\n" in s for s in sources)


@pytest.mark.parametrize("name", DEFINITIONS)
def test_state_round_trips_exactly(project_fmus, name):
    h = STEP_SIZE.get(name, 0.002)
    if not getattr(models, name).can_save_state:  # the DcpGateway: DCP 1.0 has no PDU to save a slave's state
        assert read_model_description(str(project_fmus[name])).coSimulation.canGetAndSetFMUstate is False
        with instance(project_fmus[name], INTERESTING.get(name)) as (slave, md):
            step_and_read(slave, md, 0.0, h, 5)
            with pytest.raises(Exception, match="fmi2GetFMUstate failed"):
                slave.getFMUstate()
        return
    with instance(project_fmus[name], INTERESTING.get(name)) as (slave, md):
        step_and_read(slave, md, 0.0, h, 40)
        state = slave.getFMUstate()
        first = step_and_read(slave, md, 40 * h, h, 30)
        slave.setFMUstate(state)
        again = step_and_read(slave, md, 40 * h, h, 30)
        serialized = slave.serializeFMUstate(state)
        slave.freeFMUstate(state)
        step_and_read(slave, md, 70 * h, h, 10)
        restored = slave.deSerializeFMUstate(serialized)
        slave.setFMUstate(restored)
        third = step_and_read(slave, md, 40 * h, h, 30)
        slave.freeFMUstate(restored)
    assert first == again == third
    assert any(row != first[0] for row in first), "the outputs should move, or the test shows nothing"


def test_exception_in_a_step_reaches_the_importers_log(test_fmus):
    messages = []

    def logger(env, instance_name, status, category, message):
        messages.append((instance_name.decode(), status, message.decode()))

    with instance(test_fmus["Faulty"], {"fail_at": 0.005}, logger=logger, name="faulty_1") as (slave, md):
        slave.doStep(0.0, 0.005)
        with pytest.raises(Exception, match=r"status 3 \(error\)"):
            slave.doStep(0.005, 0.01)
    errors = [m for m in messages if m[1] == 3]
    assert errors, messages
    name, _, text = errors[0]
    assert name == "faulty_1"
    assert "faulty_1: ValueError in fmi2DoStep at t=0.005 s" in text
    assert "deliberate failure: 100%% broken" in text  # '%' escaped for printf-style loggers


MISUSE = """
import sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
fmu, what = sys.argv[1], sys.argv[2]
md = read_model_description(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="misuse")
callbacks = fmi2CallbackFunctions()
callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message: print(message.decode()))
slave.instantiate(callbacks=callbacks)
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
slave.exitInitializationMode()
slave.setReal([vr["true_value"]], [0.5])
print("read", slave.getReal([vr["measured_value"], vr["true_value"]]))
try:
    if what == "set output":
        slave.setReal([vr["measured_value"]], [1.0])
    else:
        slave.getBoolean([vr["delay"]])
except Exception as e:
    print("raised", e)
sys.stdout.flush()
"""


@pytest.mark.parametrize(
    "what, message",
    [
        ("set output", "Variable 'measured_value' (valueReference={measured_value}) is an output: it cannot be set"),
        ("wrong type", "Variable with valueReference={delay} is not of type Boolean!"),
    ],
)
def test_an_output_cannot_be_set_and_a_wrong_type_is_named(project_fmus, what, message):
    fmu = project_fmus["Sensor"]
    vr = {v.name: v.valueReference for v in read_model_description(str(fmu)).modelVariables}
    done = subprocess.run([sys.executable, "-c", MISUSE, str(fmu), what], capture_output=True, text=True, timeout=120)
    assert "read [0.5, 0.5]" in done.stdout, done.stdout + done.stderr
    assert message.format(**vr) in done.stdout and "raised fmi2" in done.stdout, done.stdout


PROBE = """
from flexfmu import fmi
from flexfmu.model import Model
from flexfmu.variables import Variable


class ProbeModel(Model):
    \"\"\"Gain of {gain}.\"\"\"
    variables = (Variable("u", "input", 1.0, "", "Input"),
                 Variable("y", "output", 0.0, "", "Output"))

    def initialize(self, start_time):
        self.y = {gain} * self.u

    def step(self, time, step_size):
        self.y = {gain} * self.u


class Probe(fmi.ModelSlave):
    model_class = ProbeModel
"""

LOAD_BOTH = """
import sys
from fmpy import simulate_fmu
for path in sys.argv[1:]:
    print(simulate_fmu(path, stop_time=0.02, step_size=0.01)['y'][-1])
"""


def _outputs_in_one_process(*fmus: Path) -> list[float]:
    out = subprocess.run([sys.executable, "-c", LOAD_BOTH, *map(str, fmus)], capture_output=True, text=True, check=True)
    return [float(x) for x in out.stdout.split()]


def test_two_fmus_whose_modules_share_a_name_do_not_cross_talk(tmp_path):
    fmus = {}
    for gain in (2, 3):
        src = tmp_path / f"defs{gain}"
        src.mkdir()
        (src / "probe.py").write_text(PROBE.format(gain=gain))
        fmus[gain] = builder.build_fmus(out_dir=tmp_path / f"out{gain}", fmus_dir=src)[0]
    assert _outputs_in_one_process(fmus[2], fmus[3]) == [2.0, 3.0]
    assert _outputs_in_one_process(fmus[3], fmus[2]) == [3.0, 2.0]


def test_two_versions_of_the_library_do_not_cross_talk(tmp_path, project_fmus, monkeypatch):
    library = tmp_path / "lib" / "flexfmu"
    shutil.copytree(builder.LIBRARY, library, ignore=shutil.ignore_patterns("__pycache__"))
    sensor = library / "models" / "sensor.py"
    sensor.write_text(
        sensor.read_text().replace(
            "y = self.gain * u + self.offset + noise", "y = self.gain * u + self.offset + noise + 10.0"
        )
    )
    monkeypatch.setattr(builder, "LIBRARY", library)
    other = builder.build_fmus(["Sensor"], out_dir=tmp_path / "out")[0]
    ours = project_fmus["Sensor"]
    script = """
import sys
from fmpy import simulate_fmu
for path in sys.argv[1:]:
    print(simulate_fmu(path, stop_time=0.02, step_size=0.01, start_values={'true_value': 1.0})['measured_value'][-1])
"""
    for order in ((ours, other), (other, ours)):
        out = subprocess.run(
            [sys.executable, "-c", script, *map(str, order)], capture_output=True, text=True, check=True
        )
        values = dict(zip(order, map(float, out.stdout.split())))
        assert values == {ours: 1.0, other: 11.0}


def test_a_build_folder_that_cannot_be_written_is_a_clear_error(tmp_path, capsys):
    """A user who cannot write the build folder (here: a path through a file, since the tests run as
    root): the build stops before anything is built, naming the folder and the fix, exit 2."""
    from flexfmu.cli import main

    blocker = tmp_path / "not_a_folder"
    blocker.write_text("")
    with pytest.raises(builder.BuildError, match="cannot write the build folder") as caught:
        builder.build_fmus(["Sensor"], out_dir=blocker / "fmus")
    assert str(blocker / "fmus") in str(caught.value) and "flexfmu build --out DIR" in str(caught.value)
    assert main(["build", "Sensor", "--out", str(blocker / "fmus")]) == 2
    assert "error: " in capsys.readouterr().err and not (blocker / "fmus").exists()
