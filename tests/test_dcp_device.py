"""`flexfmu device MODEL --protocol dcp`: a model served as a DCP 1.0 slave on UDP, driven by
flexfmu's DCP master (flexfmu/dcp/master.py) as a separate process would be; its faults: a port
taken, a master that vanishes, a slave killed mid-run. Everything runs on 127.0.0.1."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
from dcp_slaves import Slave

from flexfmu import models
from flexfmu.dcp import description
from flexfmu.dcp.constants import OpMode, State
from flexfmu.dcp.master import DcpMaster, SlaveFailure, SlaveTimeout
from flexfmu.gateway.device import free_port

pytestmark = pytest.mark.integration


def start_slave(tmp_path: Path, model: str = "sensor", *options: str) -> tuple[Slave, Path, int]:
    slave = Slave(tmp_path, model, *options)
    assert str(slave.dcpx) in slave.announced and f"udp://127.0.0.1:{slave.port}" in slave.announced
    return slave, slave.dcpx, slave.port


def end(slave: Slave) -> str:
    return slave.end()


def master_of(dcpx: Path, mode: OpMode = OpMode.NRT, timeout: float = 2.0) -> DcpMaster:
    desc = description.read(dcpx)
    inputs = [v for v in desc.variables if v.name == "true_value"]
    outputs = [v for v in desc.variables if v.name == "measured_value"]
    return DcpMaster(desc, inputs, outputs, op_mode=mode, timeout=timeout)


def test_a_sensor_served_over_udp_in_nrt_gives_the_sensor_s_outputs_bit_for_bit(tmp_path):
    proc, dcpx, _ = start_slave(tmp_path)
    try:
        master = master_of(dcpx)
        assert master.start([0.0]) == [0.0]
        master.run()
        sensor, h = models.Sensor(), float(master.desc.resolution)
        sensor.initialize(0.0)
        for k in range(300):
            u = 0.01 * k * k - 0.5 * k
            got = master.do_step(1, [u])
            sensor.true_value = u
            sensor.update_outputs(k * h)
            assert got == [sensor.measured_value], k
            sensor.step(k * h, h)
        master.stop()
        assert master.state == State.ALIVE
        master.close()
    finally:
        stderr = end(proc)
    assert "registered with the master" in stderr


def test_in_srt_the_slave_steps_on_its_own_clock_and_sends_as_it_goes(tmp_path):
    proc, dcpx, _ = start_slave(tmp_path)
    try:
        master = master_of(dcpx, OpMode.SRT)
        master.start([1.0])
        master.send_inputs([1.0])
        master.run()
        started, received = time.monotonic(), 0
        while time.monotonic() - started < 0.5:
            if master.latest(wait=0.05) is not None:
                received += 1
        master.stop()
        master.close()
    finally:
        end(proc)
    # a 1 ms resolution: about 500 steps in 0.5 s, each sending its outputs (loaded machines lag)
    assert 100 <= received <= 600, received


def test_a_port_taken_is_refused_with_the_fix(tmp_path):
    proc, _, port = start_slave(tmp_path)
    try:
        second = subprocess.run(
            [
                sys.executable,
                "-m",
                "flexfmu",
                "device",
                "sensor",
                "--protocol",
                "dcp",
                "--port",
                str(port),
                "--dcpx",
                str(tmp_path / "b.dcpx"),
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        end(proc)
    assert second.returncode != 0
    assert f"udp://127.0.0.1:{port}" in second.stderr and "choose a free --port" in second.stderr, second.stderr


def test_a_master_that_vanishes_is_dropped_after_the_heartbeat_and_another_may_register(tmp_path):
    """The first master registers and configures, then stops talking (its process killed, say); the
    slave goes to its error states after the heartbeat interval (2 s) and back to ALIVE after another."""
    proc, dcpx, _ = start_slave(tmp_path)
    try:
        first = master_of(dcpx)
        first.start([0.0])
        first.sock.close()  # gone without a word
        second = master_of(dcpx)
        assert second.start([0.0]) == [0.0]  # a slave of its own at the same address meanwhile
        second.stop()
        second.close()
        time.sleep(4.5)
    finally:
        stderr = end(proc)
    assert "heartbeat missed" in stderr and "deregistered, ALIVE again" in stderr, stderr


def test_a_slave_killed_mid_run_fails_the_step_within_the_timeout_naming_the_slave(tmp_path):
    proc, dcpx, port = start_slave(tmp_path)
    master = master_of(dcpx, timeout=0.5)
    try:
        master.start([0.0])
        master.run()
        master.do_step(1, [0.1])
        proc.proc.kill()
        proc.proc.wait()
        started = time.monotonic()
        with pytest.raises(SlaveFailure) as failed:
            master.do_step(1, [0.2])
        assert time.monotonic() - started < 1.5
    finally:
        master.close()
        end(proc)
    message = str(failed.value)
    assert f"'Sensor' at udp://127.0.0.1:{port}" in message and "RUNNING" in message, message
    assert isinstance(failed.value, SlaveTimeout)


def test_the_cli_refuses_a_key_for_dcp_and_names_an_unknown_model(tmp_path):
    keyed = subprocess.run(
        [sys.executable, "-m", "flexfmu", "device", "sensor", "--protocol", "dcp", "--key-file", str(tmp_path / "k")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert keyed.returncode != 0 and "DCP 1.0 has no authentication" in keyed.stderr
    unknown = subprocess.run(
        [sys.executable, "-m", "flexfmu", "device", "no_such", "--protocol", "dcp", "--port", str(free_port())],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
    )
    assert unknown.returncode != 0 and "no model 'no_such'" in unknown.stderr
    assert not list(tmp_path.glob("*.dcpx"))  # nothing written for a model that is not there


def test_a_slave_whose_fmu_fails_reports_the_error_state_and_its_log_entry(tmp_path, test_fmus):
    """An FMU served as a DCP slave (by path), failing at t = 0.05 s: the slave goes to its error
    states and notifies its log entry, and the master's failure names the state and the entry."""
    slave = Slave(tmp_path, str(test_fmus["Faulty"]))
    desc = description.read(slave.dcpx)
    assert desc.can("canProvideLogOnNotification") and desc.log_categories
    u, y, fail_at = (desc.named(n) for n in ("u", "y", "fail_at"))
    assert u is not None and y is not None and fail_at is not None
    master = DcpMaster(desc, [u], [y], parameters={fail_at.value_reference: 0.05}, timeout=2.0)
    try:
        master.start([1.0])
        master.run()
        made = 0
        with pytest.raises(SlaveFailure) as failed:
            while made < 200:
                master.do_step(1, [1.0])
                made += 1
        assert made == 50  # the steps from t = 0 to 0.049 s, each 1 ms
    finally:
        master.close()
        slave.end()
    message = str(failed.value)
    assert "went to ERROR_RESOLVED (error PROTOCOL_ERROR_GENERIC)" in message, message
    assert "its last log entry: the step from t=0.05" in message and "fmi2DoStep failed" in message, message
