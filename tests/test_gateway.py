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
from flexfmu.importer.errors import InputError
from flexfmu.master.errors import ComponentFailure
from flexfmu.models import UdpGateway
from flexfmu.ssp import ssd_writer as ssd

VISION = dict(sample_period=1 / 60, delay=0.03, quantization=0.001, offset=0.0005)
COMMAND = dict(table="0 0; 0.5 0; 0.5 0.3; 1.5 0.3; 2.5 -0.1", interpolation="linear")


def vision_system(tmp_path, fmus, port: int | None, stop: float = 3.0, **gateway) -> object:
    if port is None:
        vision = ssd.component("vision", fmus["Sensor"], "0.002", **VISION)
        wire = "vision.true_value"
    else:
        params = ";".join(f"{k}={v!r}" for k, v in VISION.items())
        vision = ssd.component(
            "vision", fmus["UdpGateway"], "0.002", device_port=port, device_parameters=params, **gateway
        )
        wire = "vision.u_1"
    return ssd.write(
        tmp_path / f"vision_{port}.ssd",
        [ssd.component("command", fmus["Scenario"], "0.002", **COMMAND), vision],
        [f"command.signal_1->{wire}"],
        stop=stop,
    )


@pytest.fixture
def limited_device():
    """A sensor device in a thread that answers `requests` datagrams and then goes away."""
    threads = []

    def start(requests: int) -> int:
        # the device binds a free port itself and reports it: a port chosen here first could be
        # taken by another socket before the device binds it (seen once in CI: EADDRINUSE)
        bound: list[int] = []
        ready = threading.Event()
        t = threading.Thread(
            target=serve,
            args=("sensor", 0),
            daemon=True,
            kwargs={"requests": requests, "on_bound": lambda port: (bound.append(port), ready.set())},
        )
        t.start()
        threads.append(t)
        assert ready.wait(10), "the device thread did not bind a port"
        return bound[0]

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
    warnings = gw.take_warnings()  # said once, at the first lost reply, for the FMU to log as a Warning
    assert (
        len(warnings) == 1
        and f"device at 127.0.0.1:{port} did not answer the request for outputs at t=0.1" in warnings[0]
        and "policy 'hold' keeps its last outputs" in warnings[0]
    )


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
    with pytest.raises(InputError, match="no model 'laser'.*give one of: .*Sensor"):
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


# -- trust: only the device answers, in its session; the device takes only what a client may ask ----------


class RawClient:
    """A UDP client speaking the protocol by hand, as a careless or hostile program would."""

    def __init__(self, port: int, key: bytes | None = None):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.connect(("127.0.0.1", port))
        self.sock.settimeout(5.0)
        self.key = key

    def ask(
        self,
        kind: int,
        seq: int,
        session: int = 7,
        time: float = 0.0,
        value: float = 0.0,
        values=(),
        text: str = "",
        key: bytes | None | bool = True,
    ) -> protocol.Datagram:
        self.sock.send(
            protocol.Datagram(kind, seq, time, value, tuple(values), text, session).encode(
                self.key if key is True else key or None
            )
        )
        return protocol.decode(self.sock.recv(65536), self.key)

    def close(self) -> None:
        self.sock.close()


@pytest.fixture
def device_thread():
    """`serve` in a thread with the given key and limits; the port it listens on."""
    threads = []

    def start(key: bytes | None = None, **limits) -> int:
        from flexfmu.gateway.device import Limits

        port = free_port()
        t = threading.Thread(
            target=serve,
            args=("sensor", port),
            kwargs={"key": key, "limits": Limits(**limits), "requests": 40},
            daemon=True,
        )
        t.start()
        threads.append((t, port, key))
        threading.Event().wait(0.2)
        return port

    yield start
    for t, port, key in threads:  # answer the remaining requests so that the thread ends
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for _ in range(40):
                s.sendto(protocol.Datagram(protocol.OUTPUTS, 0).encode(key), ("127.0.0.1", port))
        t.join(timeout=5)


def test_the_device_refuses_replays_disorder_gaps_huge_and_nan_steps(device_thread):
    client = RawClient(device_thread(max_step=0.5, max_saves=2))
    try:
        assert client.ask(protocol.STEP, 1, value=0.01).text == "RuntimeError: no such session: send INIT first"
        assert client.ask(protocol.INIT, 10, text="sample_period=0").kind == protocol.REPLY
        assert client.ask(protocol.STEP, 11, time=0.0, value=0.01, values=(1.0,)).kind == protocol.REPLY
        replay = client.ask(protocol.STEP, 11, time=0.0, value=0.01, values=(1.0,))
        assert replay.kind == protocol.ERROR and "request 11 is not newer than the last one (11)" in replay.text
        assert "not newer" in client.ask(protocol.STEP, 5, time=0.01, value=0.01).text  # out of order
        gap = client.ask(protocol.STEP, 12, time=0.5, value=0.01)
        assert "a STEP from t=0.5 s, and the device is at t=0.01 s" in gap.text
        assert (
            "step size 100000.0 s: give one above 0 and at most 0.5 s"
            in client.ask(protocol.STEP, 13, time=0.01, value=1e5).text
        )
        assert "must be finite" in client.ask(protocol.STEP, 14, time=0.01, value=float("nan")).text
        assert "no such session" in client.ask(protocol.STEP, 15, session=8, time=0.01, value=0.01).text
        assert client.ask(protocol.SAVE, 16).kind == client.ask(protocol.SAVE, 17).kind == protocol.REPLY
        assert "2 states are saved already" in client.ask(protocol.SAVE, 18).text
        assert client.ask(protocol.STEP, 19, time=0.01, value=0.01).kind == protocol.REPLY  # still served
    finally:
        client.close()


def test_an_idle_client_is_dropped(device_thread):
    client = RawClient(device_thread(idle_timeout=0.2))
    try:
        assert client.ask(protocol.INIT, 1).kind == protocol.REPLY
        threading.Event().wait(0.6)
        client.ask(protocol.OUTPUTS, 2)  # wakes the loop, which drops idle clients
        assert "no such session" in client.ask(protocol.OUTPUTS, 3).text
    finally:
        client.close()


def test_a_keyed_device_answers_only_authenticated_datagrams(device_thread):
    key = b"0123456789abcdef0123456789abcdef"
    client = RawClient(device_thread(key=key), key=key)
    try:
        assert client.ask(protocol.INIT, 1).kind == protocol.REPLY
        plain = client.ask(protocol.OUTPUTS, 2, key=None)
        assert plain.kind == protocol.ERROR and "not authenticated, and a key is set here" in plain.text
        forged = client.ask(protocol.OUTPUTS, 3, key=b"another key of sixteen bytes or more")
        assert forged.kind == protocol.ERROR and "does not match the key" in forged.text
        assert client.ask(protocol.OUTPUTS, 4).kind == protocol.REPLY
    finally:
        client.close()


def test_the_gateway_takes_only_its_own_sessions_reply_from_the_device():
    """A fake device answers each request first with forged replies (another session, another
    sequence number, a flood from a second socket), then with the true one: the gateway records the
    true one only, and its socket is bound to the interface that reaches the device, not 0.0.0.0."""
    device = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    device.bind(("127.0.0.1", 0))
    forger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    stop_flag = threading.Event()

    def fake_device() -> None:
        device.settimeout(0.2)
        while not stop_flag.is_set():
            try:
                data, peer = device.recvfrom(65536)
            except TimeoutError:
                continue
            d = protocol.decode(data)
            for seq in range(d.seq - 3, d.seq + 4):  # the forger knows the port and guesses around
                forger.sendto(protocol.Datagram(protocol.REPLY, seq, values=(666.0,), session=d.session).encode(), peer)
            device.sendto(
                protocol.Datagram(protocol.REPLY, d.seq, values=(666.0,), session=d.session ^ 1).encode(), peer
            )
            device.sendto(
                protocol.Datagram(protocol.REPLY, d.seq + 1, values=(666.0,), session=d.session).encode(), peer
            )
            device.sendto(
                protocol.Datagram(protocol.REPLY, d.seq, values=(float(d.seq % 1000),), session=d.session).encode(),
                peer,
            )

    t = threading.Thread(target=fake_device, daemon=True)
    t.start()
    try:
        gw = UdpGateway()
        gw.device_port, gw.timeout = device.getsockname()[1], 5.0  # no reply is late, even on a loaded machine
        gw.initialize(0.0)
        assert gw._sock.getsockname()[0] == "127.0.0.1"
        for k in range(20):
            gw.u_1 = float(k)
            gw.update_outputs(0.01 * k)
            assert gw.y_1 == float(gw._seq % 1000) != 666.0
            gw.step(0.01 * k, 0.01)
        assert gw.lost == 0
    finally:
        stop_flag.set()
        t.join(timeout=5)
        device.close()
        forger.close()


def test_gateway_and_device_with_a_shared_key_and_with_a_wrong_one(tmp_path, project_fmus):
    key_file = tmp_path / "key"
    key_file.write_text("a shared key of thirty-two bytes\n")
    port = free_port()
    env = {**__import__("os").environ, "FLEXFMU_DEVICE_KEY": "a shared key of thirty-two bytes"}
    device = spawn("sensor", port, "127.0.0.1", env=env)
    try:
        keyed = run_system(vision_system(tmp_path, project_fmus, port, key_file=str(key_file)))
        with pytest.raises(ComponentFailure) as info:
            run_system(vision_system(tmp_path, project_fmus, port, timeout=0.2))
    finally:
        stop(device)
    direct = run_system(vision_system(tmp_path, project_fmus, None))
    np.testing.assert_array_equal(keyed["vision.y_1"], direct["vision.measured_value"])
    assert "answered, but the datagram is authenticated, and no key is set here" in info.value.message
