"""DCP 1.0 (flexfmu/dcp): the PDUs' byte layouts, the slave description, and the slave's state
machine and answers, driven PDU by PDU in this process (no sockets); a model served as a DCP slave
in NRT gives the model's own outputs."""

from __future__ import annotations

import struct
from fractions import Fraction

import pytest

from flexfmu import models
from flexfmu.dcp import description, pdus
from flexfmu.dcp.constants import DataType, Error, OpMode, PduType, Scope, State, TransportProtocol
from flexfmu.dcp.pdus import PduError, make
from flexfmu.dcp.server import describe
from flexfmu.dcp.slave import Engine
from flexfmu.dcp.states import ALLOWED
from flexfmu.dcp.unit import ModelUnit, open_unit

# each PDU's size on the wire with no payload (DCP 1.0's layouts)
SIZES = {
    PduType.STC_register: 24,
    PduType.STC_deregister: 5,
    PduType.STC_prepare: 5,
    PduType.STC_configure: 5,
    PduType.STC_initialize: 5,
    PduType.STC_run: 13,
    PduType.STC_do_step: 9,
    PduType.STC_send_outputs: 5,
    PduType.STC_stop: 5,
    PduType.STC_reset: 5,
    PduType.CFG_time_res: 12,
    PduType.CFG_steps: 10,
    PduType.CFG_input: 17,
    PduType.CFG_output: 16,
    PduType.CFG_clear: 4,
    PduType.CFG_target_network_information: 13,
    PduType.CFG_source_network_information: 13,
    PduType.CFG_parameter: 13,
    PduType.CFG_tunable_parameter: 17,
    PduType.CFG_param_network_information: 13,
    PduType.CFG_logging: 7,
    PduType.CFG_scope: 7,
    PduType.INF_state: 4,
    PduType.INF_error: 4,
    PduType.INF_log: 6,
    PduType.RSP_ack: 4,
    PduType.RSP_nack: 8,
    PduType.RSP_state_ack: 5,
    PduType.RSP_error_ack: 6,
    PduType.RSP_log_ack: 4,
    PduType.NTF_state_changed: 3,
    PduType.NTF_log: 11,
    PduType.DAT_input_output: 5,
    PduType.DAT_parameter: 5,
}


def sample(kind: PduType, tail: bytes = b"") -> pdus.Pdu:
    """A PDU of `kind` with a distinct value in every field."""
    fields = {}
    for i, (name, fmt) in enumerate(pdus.LAYOUTS[kind]):
        if fmt == pdus.TAIL:
            fields[name] = tail
        elif fmt == "16s":
            fields[name] = bytes(range(16))
        else:
            fields[name] = (i * 37 + 5) % (2 ** (8 * struct.calcsize(fmt) - 1))
    return make(kind, **fields)


def test_every_pdu_type_has_its_size_and_round_trips():
    assert set(SIZES) == set(PduType)
    for kind in PduType:
        data = sample(kind).encode()
        assert data[0] == kind and len(data) == SIZES[kind], kind.name
        assert pdus.decode(data) == sample(kind)
        if pdus.LAYOUTS[kind][-1][1] == pdus.TAIL:
            assert pdus.decode(sample(kind, b"\x01\x02").encode()).fields == sample(kind, b"\x01\x02").fields


def test_fields_are_little_endian_where_the_layout_puts_them():
    data = make(
        PduType.CFG_input, pdu_seq_id=0x0102, receiver=7, data_id=0x0304, pos=5, target_vr=0x0A0B, source_data_type=9
    ).encode()
    assert data == bytes([0x22, 0x02, 0x01, 7, 0x04, 0x03, 5, 0, 0x0B, 0x0A, 0, 0, 0, 0, 0, 0, 9])
    nack = make(PduType.RSP_nack, resp_seq_id=3, sender=1, exp_seq_id=4, error_code=Error.INVALID_STATE_ID).encode()
    assert nack == bytes([0xB1, 3, 0, 1, 4, 0, 0x0D, 0x20])
    net = make(
        PduType.CFG_target_network_information,
        pdu_seq_id=1,
        receiver=1,
        data_id=2,
        transport_protocol=TransportProtocol.UDP_IPv4,
        port=8080,
        ip_address=pdus.ip_number("127.0.0.1"),
    ).encode()
    assert net[7:9] == (8080).to_bytes(2, "little") and net[9:13] == bytes([1, 0, 0, 127])


@pytest.mark.parametrize("kind", [k for k in PduType if pdus.LAYOUTS[k][-1][1] != pdus.TAIL])
def test_a_truncated_or_overlong_pdu_is_refused_as_invalid_length(kind):
    data = sample(kind).encode()
    for wrong in (data[:-1], data + b"\x00"):
        with pytest.raises(PduError) as refused:
            pdus.decode(wrong)
        assert refused.value.error == Error.INVALID_LENGTH and kind.name in str(refused.value)


def test_an_unknown_type_id_and_an_empty_datagram_are_refused():
    with pytest.raises(PduError) as unknown:
        pdus.decode(bytes([0x55, 9, 0, 1]))
    assert unknown.value.error == Error.NOT_SUPPORTED_PDU and unknown.value.seq == 9 and "0x55" in str(unknown.value)
    with pytest.raises(PduError) as empty:
        pdus.decode(b"")
    assert empty.value.error == Error.INVALID_LENGTH


def test_the_state_table_lets_every_state_answer_a_heartbeat_and_only_alive_register():
    assert all(PduType.INF_state in allowed for allowed in ALLOWED.values())
    assert [s for s, allowed in ALLOWED.items() if PduType.STC_register in allowed] == [State.ALIVE]
    assert [s for s, allowed in ALLOWED.items() if PduType.STC_do_step in allowed] == [
        State.SYNCHRONIZING,
        State.SYNCHRONIZED,
        State.RUNNING,
    ]
    assert set(ALLOWED) == set(State)


# -- the slave description -------------------------------------------------------------------------
def test_a_model_s_description_round_trips_through_its_dcpx(tmp_path):
    desc = describe(ModelUnit(models.Sensor), "127.0.0.1", 8123)
    read = description.read(description.write(desc, tmp_path / "sensor.dcpx"))
    assert read == desc
    assert read.resolution == Fraction(1, 1000) and read.op_modes == {OpMode.NRT, OpMode.SRT}
    true_value = read.named("true_value")
    assert true_value is not None and true_value.causality == "input" and true_value.data_type == DataType.float64


@pytest.mark.parametrize(
    "change, says",
    [
        (lambda x: x.replace('valueReference="10"', 'valueReference="9"'), "valueReference 9 is 'true_value'"),
        (lambda x: x.replace("<Control", "<Kontrol"), "has no <Control host=... port=...>"),
        (lambda x: x.replace('dcpMajorVersion="1"', 'dcpMajorVersion="2"'), "flexfmu speaks DCP 1.0"),
        (lambda x: x.replace('start="0.0"', 'start="zero"', 1), "is not a float64"),
        (
            lambda x: x.replace("<TimeRes>", "<TimeRes><!-- -->").replace("<Resolution", "<Resolutio"),
            "<TimeRes><Resolution>",
        ),
        (lambda x: x[: len(x) // 2], "not well-formed XML"),
    ],
    ids=["duplicate value reference", "no control address", "DCP 2.0", "bad start", "no resolution", "cut short"],
)
def test_a_bad_dcpx_is_refused_naming_the_file_and_element(tmp_path, change, says):
    path = description.write(describe(ModelUnit(models.Sensor), "127.0.0.1", 8123), tmp_path / "sensor.dcpx")
    path.write_text(change(path.read_text()))
    with pytest.raises(description.DescriptionError) as refused:
        description.read(path)
    assert str(path) in str(refused.value) and says in str(refused.value), str(refused.value)


def test_a_dcpx_with_an_entity_is_read_without_expanding_it(tmp_path):
    path = description.write(describe(ModelUnit(models.Sensor), "127.0.0.1", 8123), tmp_path / "sensor.dcpx")
    text = path.read_text().replace(
        "<?xml version='1.0' encoding='UTF-8'?>",
        '<?xml version="1.0"?><!DOCTYPE d [<!ENTITY e SYSTEM "file:///etc/passwd">]>',
    )
    path.write_text(text.replace('dcpSlaveName="Sensor"', 'dcpSlaveName="&e;"'))
    try:
        read = description.read(path)
    except description.DescriptionError as e:
        assert str(path) in str(e)
    else:
        assert "root:" not in read.name


# -- the slave, PDU by PDU -------------------------------------------------------------------------
MASTER = ("127.0.0.1", 40000)
DATA_IN, DATA_OUT = 1, 2


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


class Drive:
    """A master of an Engine, one PDU at a time: every reply decoded."""

    def __init__(self, model: str = "sensor", heartbeat: float | None = None):
        self.unit = open_unit(model)
        self.desc = describe(self.unit, "127.0.0.1", 8123, heartbeat=heartbeat)
        self.clock = Clock()
        self.logged: list[str] = []
        self.engine = Engine(self.desc, lambda: open_unit(model), self.logged.append, now=self.clock)
        self.seq = 0

    def send(self, kind: PduType, peer=MASTER, seq: int | None = None, **fields) -> list[pdus.Pdu]:
        if seq is None:
            self.seq += 1
            seq = self.seq
        out = self.engine.receive(make(kind, pdu_seq_id=seq, receiver=1, **fields).encode(), peer)
        return [pdus.decode(data) for data, _ in out]

    def raw(self, data: bytes, peer=MASTER) -> list[pdus.Pdu]:
        return [pdus.decode(d) for d, _ in self.engine.receive(data, peer)]

    def register(self, op_mode: OpMode = OpMode.NRT) -> list[pdus.Pdu]:
        return self.send(
            PduType.STC_register,
            state_id=State.ALIVE,
            slave_uuid=pdus.uuid_bytes(self.desc.uuid),
            op_mode=op_mode,
            major_version=1,
            minor_version=0,
        )

    def vr(self, name: str) -> int:
        v = self.desc.named(name)
        assert v is not None
        return v.value_reference

    def configure(self, inputs: list[str], outputs: list[str]) -> None:
        res = self.desc.resolution
        acks = [
            *self.send(PduType.CFG_time_res, numerator=res.numerator, denominator=res.denominator),
            *self.send(PduType.CFG_scope, data_id=DATA_IN, scope=Scope.Initialization_Run_NonRealTime),
            *self.send(PduType.CFG_scope, data_id=DATA_OUT, scope=Scope.Initialization_Run_NonRealTime),
        ]
        for pos, name in enumerate(inputs):
            acks += self.send(
                PduType.CFG_input, data_id=DATA_IN, pos=pos, target_vr=self.vr(name), source_data_type=DataType.float64
            )
        for pos, name in enumerate(outputs):
            acks += self.send(PduType.CFG_output, data_id=DATA_OUT, pos=pos, source_vr=self.vr(name))
        acks += self.send(PduType.CFG_steps, steps=1, data_id=DATA_OUT)
        for kind, data_id, port in (
            (PduType.CFG_source_network_information, DATA_IN, 8123),
            (PduType.CFG_target_network_information, DATA_OUT, 40001),
        ):
            acks += self.send(
                kind,
                data_id=data_id,
                transport_protocol=TransportProtocol.UDP_IPv4,
                port=port,
                ip_address=pdus.ip_number("127.0.0.1"),
            )
        assert {p.type_id for p in acks} == {PduType.RSP_ack}, [str(p) for p in acks]

    def to_running(self, inputs: list[str], outputs: list[str]) -> None:
        self.register()
        self.configure(inputs, outputs)
        for kind, state in (
            (PduType.STC_prepare, State.CONFIGURATION),
            (PduType.STC_configure, State.PREPARED),
            (PduType.STC_run, State.CONFIGURED),
            (PduType.STC_run, State.SYNCHRONIZED),
        ):
            extra = {"start_time": 0} if kind == PduType.STC_run else {}
            replies = self.send(kind, state_id=state, **extra)
            assert replies[0].type_id == PduType.RSP_ack, [str(p) for p in replies]
        assert self.engine.state == State.RUNNING

    def step(self, values: list[float]) -> list[float]:
        body = b"".join(struct.pack("<d", v) for v in values)
        self.raw(make(PduType.DAT_input_output, pdu_seq_id=self.seq, data_id=DATA_IN, payload=body).encode())
        self.send(PduType.STC_do_step, state_id=State.RUNNING, steps=1)
        sent = self.send(PduType.STC_send_outputs, state_id=State.COMPUTED)
        (data,) = [p for p in sent if p.type_id == PduType.DAT_input_output]
        n = len(data["payload"]) // 8
        return list(struct.unpack(f"<{n}d", data["payload"]))


def states(replies: list[pdus.Pdu]) -> list[State]:
    return [State(p["state_id"]) for p in replies if p.type_id == PduType.NTF_state_changed]


def test_the_slave_walks_the_state_machine_notifying_every_state():
    d = Drive()
    replies = d.register()
    assert replies[0].type_id == PduType.RSP_ack and states(replies) == [State.CONFIGURATION]
    d.configure(["true_value"], ["measured_value"])
    assert states(d.send(PduType.STC_prepare, state_id=State.CONFIGURATION)) == [State.PREPARING, State.PREPARED]
    assert states(d.send(PduType.STC_configure, state_id=State.PREPARED)) == [State.CONFIGURING, State.CONFIGURED]
    assert states(d.send(PduType.STC_initialize, state_id=State.CONFIGURED)) == [State.INITIALIZING, State.INITIALIZED]
    sent = d.send(PduType.STC_send_outputs, state_id=State.INITIALIZED)
    assert states(sent) == [State.SENDING_I, State.CONFIGURED]
    assert [p.type_id for p in sent].count(PduType.DAT_input_output) == 1
    assert states(d.send(PduType.STC_run, state_id=State.CONFIGURED, start_time=0)) == [
        State.SYNCHRONIZING,
        State.SYNCHRONIZED,
    ]
    assert states(d.send(PduType.STC_run, state_id=State.SYNCHRONIZED, start_time=0)) == [State.RUNNING]
    assert states(d.send(PduType.STC_do_step, state_id=State.RUNNING, steps=1)) == [State.COMPUTING, State.COMPUTED]
    assert states(d.send(PduType.STC_send_outputs, state_id=State.COMPUTED)) == [State.SENDING_D, State.RUNNING]
    assert states(d.send(PduType.STC_stop, state_id=State.RUNNING)) == [State.STOPPING, State.STOPPED]
    assert states(d.send(PduType.STC_reset, state_id=State.STOPPED)) == [State.CONFIGURATION]
    assert states(d.send(PduType.STC_deregister, state_id=State.CONFIGURATION)) == [State.ALIVE]
    assert d.engine.master is None and d.engine.unit is None


def test_a_model_served_in_nrt_gives_the_model_s_own_outputs_bit_for_bit():
    """Each STC_do_step: the outputs of the step's start from the inputs sent, then the step; a
    Sensor driven the same way in this process gives the same numbers."""
    d = Drive()
    d.to_running(["true_value"], ["measured_value"])
    model = models.Sensor()
    model.initialize(0.0)
    h = float(d.desc.resolution)
    for k in range(400):
        u = 0.3 * k - 0.002 * k * k
        got = d.step([u])
        model.true_value = u
        model.update_outputs(k * h)
        assert got == [model.measured_value], k
        model.step(k * h, h)


def test_refusals_are_answered_with_the_error_code_and_the_slave_stays_usable():
    d = Drive()
    wrong_uuid = d.send(
        PduType.STC_register,
        state_id=State.ALIVE,
        slave_uuid=bytes(16),
        op_mode=OpMode.NRT,
        major_version=1,
        minor_version=0,
    )
    assert [(p.type_id, p["error_code"]) for p in wrong_uuid] == [(PduType.RSP_nack, Error.INVALID_UUID)]
    not_now = d.send(PduType.STC_prepare, state_id=State.ALIVE)
    assert not_now[0]["error_code"] == Error.PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE
    d.register()
    wrong_state = d.send(PduType.STC_prepare, state_id=State.RUNNING)
    assert wrong_state[0]["error_code"] == Error.INVALID_STATE_ID
    skipped = d.send(PduType.STC_prepare, state_id=State.CONFIGURATION, seq=d.seq + 5)
    assert skipped[0]["error_code"] == Error.INVALID_SEQUENCE_ID and skipped[0]["exp_seq_id"] == d.seq + 1
    truncated = d.raw(bytes([PduType.STC_prepare, d.seq + 1, 0, 1]))
    assert truncated[0]["error_code"] == Error.INVALID_LENGTH
    unknown = d.raw(bytes([0x3F, d.seq + 1, 0, 1, 0]))
    assert unknown[0]["error_code"] == Error.NOT_SUPPORTED_PDU
    other = d.send(PduType.INF_state, peer=("127.0.0.1", 40999), seq=1)
    assert other[0].type_id == PduType.RSP_nack and other[0]["error_code"] == Error.PROTOCOL_ERROR_GENERIC
    incomplete = d.send(PduType.STC_prepare, state_id=State.CONFIGURATION)
    assert incomplete[0]["error_code"] == Error.INCOMPLETE_CONFIG_TIME_RESOLUTION
    bad_vr = d.send(PduType.CFG_input, data_id=1, pos=0, target_vr=999, source_data_type=DataType.float64)
    assert bad_vr[0]["error_code"] == Error.INVALID_VALUE_REFERENCE
    assert d.engine.state == State.CONFIGURATION  # none of it moved the slave
    d.configure(["true_value"], ["measured_value"])
    assert states(d.send(PduType.STC_prepare, state_id=State.CONFIGURATION)) == [State.PREPARING, State.PREPARED]


def test_a_missed_heartbeat_leads_to_the_error_states_and_a_silent_master_is_forgotten():
    d = Drive(heartbeat=0.5)
    d.register()
    assert d.send(PduType.INF_state)[0]["state_id"] == State.CONFIGURATION
    d.clock.t += 0.4
    assert d.engine.tick() == []  # within the interval
    d.clock.t += 0.2
    assert states([pdus.decode(x) for x, _ in d.engine.tick()]) == [State.ERROR_HANDLING, State.ERROR_RESOLVED]
    error = d.send(PduType.INF_error)
    assert error[0].type_id == PduType.RSP_error_ack and error[0]["error_code"] == Error.PROTOCOL_ERROR_HEARTBEAT_MISSED
    d.clock.t += 0.6
    assert states([pdus.decode(x) for x, _ in d.engine.tick()]) == [State.ALIVE]
    assert d.engine.master is None
    again = Drive(heartbeat=0.5)
    again.engine = d.engine
    assert again.register()[0].type_id == PduType.RSP_ack  # a new master may register


def test_a_unit_that_fails_takes_the_slave_to_the_error_states_with_the_reason():
    d = Drive()
    d.to_running(["true_value"], ["measured_value"])
    assert d.engine.unit is not None

    def broken(time: float, step_size: float) -> None:
        raise FloatingPointError("the model diverged")

    d.engine.unit.step = broken  # type: ignore[method-assign]
    replies = d.send(PduType.STC_do_step, state_id=State.RUNNING, steps=1)
    assert states(replies) == [State.COMPUTING, State.ERROR_HANDLING, State.ERROR_RESOLVED]
    assert "FloatingPointError: the model diverged" in d.engine.last_log
    assert states(d.send(PduType.STC_reset, state_id=State.ERROR_RESOLVED)) == [State.CONFIGURATION]
