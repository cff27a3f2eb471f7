"""UdpGateway FMU and `flexfmu device`: a component swapped for a process behind UDP (hardware in
the loop). Everything runs on 127.0.0.1; every device process or thread is ended by its test."""
from __future__ import annotations

import socket
import threading

import numpy as np
import pytest

from flexfmu import run_system
from flexfmu.gateway import protocol
from flexfmu.gateway.device import free_port, serve, spawn, stop
from flexfmu.master import ssd_writer as ssd
from flexfmu.master.errors import ComponentFailure
from flexfmu.models import UdpGateway
from flexfmu.models.udp_gateway import DeviceTimeout

VISION = dict(sample_period=1 / 60, delay=0.03, quantization=0.001, offset=0.0005)
COMMAND = dict(table="0 0; 0.5 0; 0.5 0.3; 1.5 0.3; 2.5 -0.1", interpolation="linear")


def vision_system(tmp_path, fmus, port: int | None, stop: float = 3.0, **gateway) -> object:
    if port is None:
        vision = ssd.component("vision", fmus["Sensor"], "0.002", **VISION)
        wire = "vision.true_value"
    else:
        params = ";".join(f"{k}={v!r}" for k, v in VISION.items())
        vision = ssd.component("vision", fmus["UdpGateway"], "0.002", device_port=port, device_parameters=params,
                               **gateway)
        wire = "vision.u_1"
    return ssd.write(tmp_path / f"vision_{port}.ssd", [
        ssd.component("command", fmus["Scenario"], "0.002", **COMMAND), vision], [f"command.signal_1->{wire}"],
        stop=stop)


@pytest.fixture
def limited_device():
    """A sensor device in a thread that answers `requests` datagrams and then goes away."""
    threads = []

    def start(requests: int) -> int:
        port = free_port()
        t = threading.Thread(target=serve, args=("sensor", port), kwargs={"requests": requests}, daemon=True)
        t.start()
        threads.append(t)
        for _ in range(400):  # until the thread has bound the port
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
                try:
                    probe.bind(("127.0.0.1", port))
                except OSError:
                    break
            threading.Event().wait(0.005)
        return port

    yield start
    for t in threads:
        t.join(timeout=5)


def test_gateway_and_device_give_the_sensor_fmu_signal_bit_for_bit(tmp_path, project_fmus):
    port = free_port()
    device = spawn("sensor", port)
    try:
        through_udp = run_system(vision_system(tmp_path, project_fmus, port))
    finally:
        stop(device)
    direct = run_system(vision_system(tmp_path, project_fmus, None))
    np.testing.assert_array_equal(through_udp.time, direct.time)
    np.testing.assert_array_equal(through_udp["vision.y_1"], direct["vision.measured_value"])
    assert np.ptp(direct["vision.measured_value"]) > 0.3  # the signal does move
    assert through_udp["vision.lost"].max() == 0


def test_no_device_stops_at_initialization_with_how_to_start_one(tmp_path, project_fmus):
    port = free_port()  # nothing listens there
    with pytest.raises(ComponentFailure) as info:
        run_system(vision_system(tmp_path, project_fmus, port, timeout=0.05))
    assert f"no device answered at 127.0.0.1:{port}" in str(info.value)
    assert f"flexfmu device sensor --port {port}" in str(info.value)


def test_hold_policy_keeps_the_last_outputs_and_counts_lost_replies(limited_device):
    port = limited_device(1 + 2 * 10)  # INIT, then OUTPUTS + STEP for ten steps
    # a generous timeout: with 50 ms this failed once in a full, loaded test run and passed alone (the five lost
    # steps now wait 2.5 s)
    gw = UdpGateway()
    gw.device_port, gw.timeout, gw.device_parameters = port, 0.25, "noise_std=0;sample_period=0"
    gw.initialize(0.0)
    t, h = 0.0, 0.01
    for k in range(15):
        gw.u_1 = 1.0 + k
        gw.update_outputs(t)
        gw.step(t, h)
        t += h
    assert gw.lost == 2 * 5  # the last five steps lost both replies
    assert gw.y_1 == 10.0  # the output of the tenth step, held


def test_discard_policy_fails_the_run_and_keeps_what_was_recorded(tmp_path, project_fmus, limited_device):
    port = limited_device(1 + 1 + 2 * 100)  # INIT, the initial outputs, then 100 steps of 2 ms
    with pytest.raises(ComponentFailure) as info:
        run_system(vision_system(tmp_path, project_fmus, port, stop=1.0, policy="discard", timeout=0.05))
    failure = info.value
    assert (failure.component, failure.status) == ("vision", "Discard")
    assert "did not answer" in failure.message and "policy 'discard'" in failure.message
    assert 0.1 <= failure.time <= 0.3  # about 100 steps of 2 ms were answered
    assert failure.result.time[-1] == pytest.approx(failure.time)
    lost = failure.result["vision.lost"]
    assert lost[-1] == 1 and not lost[:-1].any()  # the reading at the failure shows the lost reply


def test_device_refusal_is_reported_with_its_reason(limited_device):
    port = limited_device(1)
    gw = UdpGateway()
    gw.device_port, gw.device_parameters = port, "no_such_parameter=1"
    with pytest.raises(RuntimeError, match=r"refused: .*no_such_parameter"):
        gw.initialize(0.0)


def test_bad_policy_is_refused_before_anything_is_sent():
    gw = UdpGateway()
    gw.policy = "retry"
    with pytest.raises(ValueError, match="parameter 'policy' = 'retry': give 'hold' or 'discard'"):
        gw.initialize(0.0)


def test_datagrams_round_trip_and_garbage_is_rejected():
    step = protocol.Datagram(protocol.STEP, 42, 1.5, 0.002, (1.0, -2.5))
    init = protocol.Datagram(protocol.INIT, 1, 0.0, text="delay=0.03;seed=7")
    assert protocol.decode(step.encode()) == step and protocol.decode(init.encode()) == init
    with pytest.raises(ValueError):
        protocol.decode(b"not a datagram")


def test_unknown_device_model_is_named():
    with pytest.raises(ValueError, match="no model 'laser'; give one of: .*Sensor"):
        serve("laser", free_port(), requests=1)


def test_signal_lists_choose_the_device_variables():
    from flexfmu.gateway.device import Device

    arm = Device("gravity_arm")
    init = protocol.Datagram(protocol.INIT, 1, 0.0, text="tip_mass=1.69\nmotor_angle\nactual_tip_mass,tip_angle")
    mass, tip_at_rest = arm.handle(init).values  # actual_tip_mass, then tip_angle, as asked
    assert mass == 1.69
    t, moved = 0.0, tip_at_rest
    for k in range(20):  # u_1 is the motor angle: the hub turns 0.1 rad and the tip follows
        moved = arm.handle(protocol.Datagram(protocol.STEP, 2 + k, t, 0.002, (tip_at_rest + 0.1,))).values[1]
        t += 0.002
    assert moved - tip_at_rest > 0.02
    with pytest.raises(ValueError, match=r"GravityArm has no output 'tip_position'; its outputs: tip_angle"):
        arm.handle(protocol.Datagram(protocol.INIT, 3, 0.0, text="\n\ntip_position"))


def test_too_many_signals_are_refused():
    gw = UdpGateway()
    gw.output_signals = "a,b,c,d,e"
    with pytest.raises(ValueError, match="parameter 'output_signals' = 'a,b,c,d,e': at most 4 signals"):
        gw.initialize(0.0)
