"""What an FMU does at start-up: it reads what the build computed (flexfmu/precompute.py) instead of
importing python-control or scipy.signal to compute it again, it runs bytecode compiled by the build,
and it computes afresh, with the same result, whatever the build did not store. Each case runs in a
fresh Python process, as a tool that loads the FMU would: imports are process-wide."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import extract

from flexfmu import precompute
from flexfmu.packaging import bytecode

# Drive one FMU from its extraction folder: set the settings in initialization mode, then for each
# step set the inputs and read every output; print the outputs and which heavy modules loaded.
DRIVER = """
import json, sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
folder, settings, inputs, step = sys.argv[1], json.loads(sys.argv[2]), json.loads(sys.argv[3]), float(sys.argv[4])
md = read_model_description(folder)
var = {v.name: v for v in md.modelVariables}
slave = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="startup")
slave.instantiate()
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
def put(values):
    for name, value in values.items():
        v = var[name]
        {"Real": slave.setReal, "Integer": slave.setInteger, "Boolean": slave.setBoolean,
         "String": slave.setString}[v.type]([v.valueReference], [value])
put(settings)
slave.exitInitializationMode()
outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
rows = []
for k, values in enumerate(inputs):
    put(values)
    rows.append(slave.getReal([v.valueReference for v in outputs]))
    slave.doStep(k * step, step)
slave.terminate()
slave.freeInstance()
heavy = [m for m in ("control", "scipy.signal", "scipy.linalg", "matplotlib", "pythonfmu.builder", "importlib.metadata")
         if m in sys.modules]
print(json.dumps({"rows": rows, "heavy": heavy}))
"""

# inputs that exercise each model: measurements that move, a design switch, identifier signals
CONTROLLER_INPUTS = [
    {
        "payload_position_measured": 0.01 * k,
        "hub_rate_measured": -0.02 * k,
        "reference": 0.1,
        "design_length": 0.0 if k < 5 else 0.06,
    }
    for k in range(10)
]
IDENTIFIER_INPUTS = [
    {"motor_angle": 0.3 + 0.01 * k * k, "coupling_torque": 2.0 + 0.1 * k} for k in range(80)
]  # least squares estimates from its 41st sample on (±20)
SUPERVISOR_INPUTS = [
    {
        "detected": True,
        "critical_frequency": 2.0,
        "critical_damping": 0.01,
        "critical_amplitude": 0.01,
        "updates": k + 1,
    }
    for k in range(8)
]
# a swing from the start (the pendulum free), decided on at the 78th sample (1.3 s)
SWING_INPUTS = [
    {
        "payload_position_measured": 0.005 * math.sin(4 * math.pi * k / 60),
        "payload_orientation_measured": 0.01 * math.sin(4 * math.pi * k / 60 + 1),
        "hub_rate_measured": 0.05 * math.cos(4 * math.pi * k / 60),
    }
    for k in range(85)
]
CASES = {  # FMU: (settings, inputs, step, what the stored values spare it)
    # its filters' models: the arm's modes and the matrix exponentials (and the swing calibration's runs)
    "FilterBankSupervisor": ({}, SWING_INPUTS, 1 / 60, "scipy.linalg"),
    "LqgController": ({}, CONTROLLER_INPUTS, 1 / 60, "control"),
    "Supervisor": ({"persistence": 3}, SUPERVISOR_INPUTS, 1 / 60, "control"),
    "LeastSquaresMassIdentifier": ({"cutoff_frequency": 10.0}, IDENTIFIER_INPUTS, 0.002, "scipy.signal"),
}


def drive(folder: Path, settings: dict, inputs: list[dict], step: float) -> dict:
    done = subprocess.run(
        [sys.executable, "-c", DRIVER, str(folder), json.dumps(settings), json.dumps(inputs), repr(step)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.splitlines()[-1])


def stored_table(folder: Path) -> Path:
    tables = list((folder / "resources").glob(f"flexfmu_*/{precompute.PRECOMPUTED_FILE}"))
    assert len(tables) == 1, tables
    return tables[0]


@pytest.mark.parametrize("name", sorted(CASES))
def test_stored_values_spare_the_heavy_import_and_equal_computed_ones(project_fmus, tmp_path, name):
    settings, inputs, step, spared = CASES[name]
    folder = Path(extract(str(project_fmus[name]), str(tmp_path / "fmu")))
    stored = drive(folder, settings, inputs, step)
    assert spared not in stored["heavy"], f"{name} imported {spared} at start-up although the build stored its values"
    # nor what only building or bundling needs (pythonfmu's builder, importlib.metadata: 30 ms each)
    assert "pythonfmu.builder" not in stored["heavy"] and "importlib.metadata" not in stored["heavy"]
    stored_table(folder).unlink()  # as if the build had stored nothing: computed at start-up
    computed = drive(folder, settings, inputs, step)
    assert spared in computed["heavy"]
    assert computed["rows"] == stored["rows"]
    assert any(any(x != 0.0 for x in row) for row in stored["rows"])  # the outputs move


def test_a_parameter_the_build_did_not_store_is_computed_at_start_up(project_fmus, tmp_path):
    folder = Path(extract(str(project_fmus["LeastSquaresMassIdentifier"]), str(tmp_path / "fmu")))
    at_10 = drive(folder, {"cutoff_frequency": 10.0}, IDENTIFIER_INPUTS, 0.002)
    at_5 = drive(folder, {"cutoff_frequency": 5.0}, IDENTIFIER_INPUTS, 0.002)
    assert "scipy.signal" in at_5["heavy"] and "scipy.signal" not in at_10["heavy"]
    assert at_5["rows"] != at_10["rows"]  # a different filter, not the stored one


def test_the_stored_table_is_data_and_a_pickle_in_its_place_is_refused(tmp_path):
    import pickle

    from flexfmu import states

    evil = tmp_path / precompute.PRECOMPUTED_FILE
    evil.write_bytes(pickle.dumps({"x": shutil.rmtree}))  # a callable: it would be called by pickle.loads
    with pytest.raises(states.RefusedState, match="the state is a pickle"):
        states.loads(evil.read_bytes())


def test_a_precomputed_function_computes_once_per_process_and_argument_set():
    calls = []

    @precompute.precomputed
    def slow(a: float, b: float = 2.0) -> float:
        calls.append((a, b))
        return a * b

    assert slow(3.0) == slow(3.0, 2.0) == slow(a=3.0, b=2.0) == 6.0
    assert slow(3.0, 4.0) == 12.0
    assert calls == [(3.0, 2.0), (3.0, 4.0)]


def test_every_python_file_an_fmu_carries_is_byte_compiled_and_edits_still_count(project_fmus, tmp_path):
    fmu = project_fmus["Sensor"]
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
        sources = [n for n in names if n.startswith("resources/") and n.endswith(".py")]
        assert len(sources) > 10
        for source in sources:
            cached = bytecode.cached_name(source)
            assert cached in names, f"{fmu.name}: {source} has no {cached}"
            assert int.from_bytes(z.read(cached)[4:8], "little") == 0b11  # checked hash (PEP 552)
    folder = Path(extract(str(fmu), str(tmp_path / "fmu")))
    before = sorted(p.name for p in folder.rglob("*.pyc"))
    settings = {"true_value": 0.25}
    plain = drive(folder, settings, [{}] * 3, 0.01)
    assert sorted(p.name for p in folder.rglob("*.pyc")) == before  # nothing compiled at run time
    # an edited source replaces its bytecode: the check is by the source's hash, not its date
    model = next(folder.glob("resources/flexfmu_*/models/sensor.py"))
    model.write_text(
        model.read_text().replace(
            "y = self.gain * u + self.offset + noise", "y = self.gain * u + self.offset + noise + 1.0"
        )
    )
    edited = drive(folder, settings, [{}] * 3, 0.01)
    assert [row[0] for row in edited["rows"]] == [row[0] + 1.0 for row in plain["rows"]]
