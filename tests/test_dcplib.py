"""flexfmu's DCP against DCPLib, the reference implementation of DCP 1.0 (modelica/DCPLib), both ways:
a system's DcpGateway drives DCPLib's example slaves; DCPLib's example master and a C++ master of
ours built against DCPLib drive `flexfmu device --protocol dcp`.

CI cannot download DCPLib: these tests run where FLEXFMU_THIRDPARTY names the folder that
../shared/thirdparty/build.sh built (.ci/run builds it and sets the variable); elsewhere they are
skipped with the commands that make it."""

from __future__ import annotations

import math
import os
import socket
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from dcp_slaves import Slave

from flexfmu import run_system
from flexfmu.gateway.device import free_port
from flexfmu.ssp import ssd_writer as ssd

FOLDER = Path(os.environ.get("FLEXFMU_THIRDPARTY", "/nonexistent"))
EXAMPLES = FOLDER / "dcplib-examples"
pytestmark = [
    pytest.mark.integration,
    pytest.mark.skipif(
        not (EXAMPLES / "slave" / "dcpslave").is_file(),
        reason="set FLEXFMU_THIRDPARTY to the folder ../shared/thirdparty/build.sh OUT built (apt-get install -y cmake "
        "g++ libasio-dev libxerces-c-dev libzip-dev; ../shared/thirdparty/build.sh OUT), as .ci/run does",
    ),
]
EXAMPLE_UUID = "b5279485-720d-4542-9f29-bee4d9a75ef9"  # Example-Slave-Description.xml's, which dcpmaster reads


def port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


@pytest.fixture
def port_8080():
    """DCPLib's examples listen on 127.0.0.1:8080 (and its master on 8081), fixed in their code."""
    if not (port_free(8080) and port_free(8081)):
        pytest.skip("DCPLib's examples need UDP ports 8080 and 8081 of 127.0.0.1, and something holds one")


def started(cmd: list[str], cwd: Path, log: Path) -> subprocess.Popen:
    """A DCPLib example, its (verbose) log to a file: a pipe nobody reads would fill and block it."""
    with log.open("w") as out:
        proc = subprocess.Popen(cmd, cwd=cwd, stdout=out, stderr=subprocess.STDOUT, text=True)
    time.sleep(0.5)  # its socket bound
    assert proc.poll() is None, log.read_text()
    return proc


def ended(proc: subprocess.Popen, log: Path, written: str | None = None) -> str:
    """The example's log once it is ended; with `written`, once that text is in the log (5 s at
    most): the slave writes a state change after it has sent its notification, which the master may
    take before the slave's next line is written, on a loaded machine."""
    deadline = time.monotonic() + 5.0
    while (
        written is not None and written not in log.read_text() and proc.poll() is None and time.monotonic() < deadline
    ):
        time.sleep(0.05)
    if proc.poll() is None:
        proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    return log.read_text()


def test_a_system_s_dcp_gateway_drives_dcplib_s_srt_example_slave(tmp_path, project_fmus, port_8080):
    """DCPLib's `slave/dcpslave` (soft real time, 1/100 s): y = sin(step + a) at every step. A
    constant a = 0.5 from the system; every output the gateway records is sin(k + 0.5) for its step
    k, and k counts up step by step."""
    system = ssd.write(
        tmp_path / "dcplib_srt.ssd",
        [
            ssd.component("phase", project_fmus["Scenario"], "0.01", table="0 0.5"),
            ssd.component(
                "rig",
                project_fmus["DcpGateway"],
                "0.01",
                slave_description=str(EXAMPLES / "master" / "Example-Slave-Description.xml"),
                input_signals="a",
                output_signals="y",
                mode="SRT",
                timeout=0.5,
            ),
        ],
        ["phase.signal_1->rig.u_1"],
        stop=1.5,
    )
    slave = started([str(EXAMPLES / "slave" / "dcpslave")], EXAMPLES / "slave", tmp_path / "slave.log")
    try:
        r = run_system(system, outputs=["rig.y_1", "rig.lost"])
    finally:
        log = ended(slave, tmp_path / "slave.log")
    y = r["rig.y_1"]
    steps = [min(range(1000), key=lambda k: abs(math.sin(k + 0.5) - v)) for v in y]
    assert max(abs(math.sin(k + 0.5) - v) for k, v in zip(steps, y)) < 1e-12
    assert len(set(steps)) > 100 and all(b >= a for a, b in zip(steps, steps[1:])), steps[:40]
    assert "STC_deregister" in log and "DCP state has changed to ALIVE" in log, log[-2000:]


def test_dcplib_s_example_master_drives_a_flexfmu_dcp_slave(tmp_path, test_fmus, port_8080):
    """`master/dcpmaster` as it is: it reads Example-Slave-Description.xml, registers in SRT, feeds
    the slave's output y (value reference 1) back into its input a (2) through the slave's own port,
    runs 5 s and deregisters. The slave served: a test FMU with those variables (y = sin(k + a))."""
    slave = Slave(
        tmp_path,
        str(test_fmus["SineOfStep"]),
        "--uuid",
        EXAMPLE_UUID,
        "--resolution",
        "1/100",
        "--heartbeat",
        "0",
        port=8080,
    )
    try:
        master = subprocess.run(
            [str(EXAMPLES / "master" / "dcpmaster")],
            cwd=EXAMPLES / "master",
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        log = slave.end()
    assert master.returncode == 0, master.stdout[-2000:]
    assert "registered with the master at 127.0.0.1:8081 as slave 1, SRT" in log, log
    (stopped,) = [line for line in log.splitlines() if "stopped at" in line]
    steps, taken = (int(w) for w in (stopped.split(" after ")[1].split()[0], stopped.split("; ")[1].split()[0]))
    assert 400 <= steps <= 900 and taken >= steps - 2, stopped  # ~7 s at 1/100 s, each output fed back in


def test_a_system_drives_dcplib_s_nrt_example_slave_through_the_whole_state_machine(tmp_path, project_fmus, port_8080):
    """DCPLib's `struc_param_slave` in non-real time: its structural parameter `dim` (set to 2 by
    CFG_parameter) sizes its vectors, and each STC_do_step gives y = a + 1 from the inputs sent; the
    initialization loop gives y = (1, 2). Registered, configured, initialized, run, stopped and
    deregistered by the gateway."""
    system = ssd.write(
        tmp_path / "dcplib_nrt.ssd",
        [
            ssd.component("source", project_fmus["Scenario"], "0.01", table="0 0 0; 1 0.5 -2", interpolation="linear"),
            ssd.component(
                "rig",
                project_fmus["DcpGateway"],
                "0.01",
                slave_description=str(EXAMPLES / "struc_param_master" / "StrucParam-Slave-Description.xml"),
                input_signals="a",
                output_signals="y",
                slave_parameters="dim=2",
            ),
        ],
        ["source.signal_1->rig.u_1", "source.signal_2->rig.u_2"],
        stop=1.0,
    )
    slave = started(
        [str(EXAMPLES / "struc_param_slave" / "struc_param_slave")],
        EXAMPLES / "struc_param_slave",
        tmp_path / "slave.log",
    )
    try:
        r = run_system(system)
    finally:
        log = ended(slave, tmp_path / "slave.log", written="changed to ALIVE")
    assert len(r.time) == 101
    assert (r["rig.y_1"][0], r["rig.y_2"][0]) == (1.0, 2.0)  # the slave's initialize: y[i] = i + 1
    assert np.array_equal(r["rig.y_1"][1:], r["source.signal_1"][1:] + 1.0)
    assert np.array_equal(r["rig.y_2"][1:], r["source.signal_2"][1:] + 1.0)
    assert np.all(r["rig.y_3"] == 0.0)  # beyond the vectors' length: nothing
    changes = [line.split("changed to ")[1].strip() for line in log.splitlines() if "DCP state has changed to" in line]
    for state in (
        "CONFIGURATION",
        "PREPARED",
        "CONFIGURED",
        "INITIALIZED",
        "SYNCHRONIZED",
        "RUNNING",
        "COMPUTED",
        "STOPPED",
    ):
        assert state in changes, (state, changes)
    assert changes[-1] == "ALIVE"


@pytest.fixture(scope="module")
def dcp_master(tmp_path_factory) -> Path:
    """tests/c/dcp_master.cpp, a DCP master of our own, built against DCPLib's headers."""
    exe = tmp_path_factory.mktemp("dcp_master") / "dcp_master"
    include = FOLDER / "dcplib" / "include" / "DCPLib"
    subprocess.run(
        [
            "g++",
            "-std=c++11",
            "-O1",
            "-o",
            str(exe),
            str(Path(__file__).parent / "c" / "dcp_master.cpp"),
            *(f"-I{include / part}" for part in ("core", "ethernet", "master", "xml")),
            "-DASIO_STANDALONE",
            "-lxerces-c",
            "-lpthread",
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    return exe


def test_our_cpp_master_on_dcplib_drives_flexfmu_s_sensor_slave_bit_for_bit_in_nrt(tmp_path, project_fmus, dcp_master):
    """`flexfmu device sensor --protocol dcp`, its .dcpx read by DCPLib's (validating) reader: in NRT
    the outputs the C++ master receives are those of the Sensor FMU stepped by fmpy with the same
    inputs, bit for bit; in SRT the slave steps on its clock and the master receives as it goes."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    slave = Slave(tmp_path, "sensor")
    dcpx = slave.dcpx
    try:
        nrt = subprocess.run(
            [str(dcp_master), str(dcpx), "NRT", "9", "10", "500", str(free_port())],
            capture_output=True,
            text=True,
            timeout=60,
        )
        srt = subprocess.run(
            [str(dcp_master), str(dcpx), "SRT", "9", "10", "300", str(free_port())],
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        log = slave.end()
    assert nrt.returncode == 0 and srt.returncode == 0, (nrt.stderr[-1500:], srt.stderr[-1500:])
    received = [float(line.split()[1]) for line in nrt.stdout.splitlines()]
    md = read_model_description(str(project_fmus["Sensor"]))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(project_fmus["Sensor"]), str(tmp_path / "fmu")),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="sensor",
    )
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    own = []
    for k in range(500):
        fmu.setReal([vrs["true_value"]], [0.01 * k * k - 0.5 * k])
        own.append(fmu.getReal([vrs["measured_value"]])[0])
        fmu.doStep(currentCommunicationPoint=k / 1000, communicationStepSize=0.001)  # the slave's time, k/1000
    fmu.terminate()
    fmu.freeInstance()
    assert received == own and len(set(own)) > 100
    assert len(srt.stdout.splitlines()) >= 100  # 300 steps of 1 ms on the slave's clock, received as sent
    assert "after 500 steps" in log and log.count("registered with the master") == 2, log[-2000:]
