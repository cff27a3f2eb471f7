"""A DCP 1.0 master of one slave over UDP_IPv4: registers it, configures one input and one output
data id, runs the initialization loop, runs it in NRT (one STC_do_step per step, waiting for that
step's outputs) or SRT (the slave on its own clock, its outputs taken as they come), then stops
and deregisters it. `DcpGateway` (gateway.py) is its user inside a system.

Every request waits for its response within `timeout`; a slave that does not answer, answers
RSP_nack, or reports an error state raises `SlaveFailure`, whose message names the slave, its
state, its error code and its last log entry (CFG_logging asks for errors and warnings at
configuration; INF_log reads them back). The master sends INF_state as a heartbeat where the slave monitors one.
"""

from __future__ import annotations

import selectors
import socket
import time as clock
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

from . import logs, payload, pdus
from .constants import Error, OpMode, PduType, Scope, State, TransportProtocol
from .description import DcpVariable, SlaveDescription
from .pdus import Pdu, PduError, make
from .states import allowed

INPUT_DATA_ID, OUTPUT_DATA_ID = 1, 2
_ERROR_STATES = (State.ERROR_HANDLING, State.ERROR_RESOLVED)


class SlaveFailure(RuntimeError):
    """The slave did not answer, refused a request, or went to an error state."""


class SlaveTimeout(SlaveFailure):
    """The slave did not answer within the timeout."""


class DcpMaster:
    def __init__(
        self,
        desc: SlaveDescription,
        inputs: Sequence[DcpVariable],
        outputs: Sequence[DcpVariable],
        host: str | None = None,
        port: int | None = None,
        op_mode: OpMode = OpMode.NRT,
        timeout: float = 1.0,
        slave_id: int = 1,
        parameters: dict[int, Any] | None = None,
    ):
        self.desc, self.inputs, self.outputs = desc, list(inputs), list(outputs)
        self.slave = (host or desc.host, int(port or desc.port))
        self.op_mode, self.timeout, self.slave_id = op_mode, timeout, slave_id
        self.parameters = parameters or {}
        self._in_types = [t for v in self.inputs for t in [v.data_type] * self.size(v)]
        self._out_types = [t for v in self.outputs for t in [v.data_type] * self.size(v)]
        self.state = State.ALIVE  # as the slave last said
        self.error = Error.NONE
        self._seq = 0
        self._data_seq = 0
        self._received: list[Any] | None = None  # the last output values received
        self._fresh = False  # outputs received since they were last taken
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.connect(self.slave)  # the kernel picks the interface that reaches the slave
        self.sock.setblocking(False)
        self._selector = selectors.DefaultSelector()
        self._selector.register(self.sock, selectors.EVENT_READ)
        self._beat = clock.monotonic()
        self.registered = False
        self.last_entry = ""  # the slave's newest log entry received (NTF_log), as text
        self._log_mode = 0

    def size(self, v: DcpVariable) -> int:
        """How many values variable `v` carries: 1, or its vector's length (constant, or its structural
        parameter's value as this master sets it, else its start value)."""
        if v.dimension is not None:
            return v.dimension
        if v.linked_vr is not None:
            if v.linked_vr in self.parameters:
                return int(self.parameters[v.linked_vr])
            linked = self.desc.variable(v.linked_vr)
            return int(linked.start) if linked is not None and linked.start is not None else 1
        return 1

    # -- the sequence ---------------------------------------------------------------------------------
    def start(self, start_values: Sequence[Any] = ()) -> list[Any]:
        """Register, configure, prepare and configure the slave, then one initialization loop with
        `start_values` as its inputs: its initial outputs."""
        self._request(
            PduType.STC_register,
            state_id=State.ALIVE,
            slave_uuid=pdus.uuid_bytes(self.desc.uuid),
            op_mode=self.op_mode,
            major_version=1,
            minor_version=0,
        )
        self.registered = True
        self._await(State.CONFIGURATION)
        self._configure()
        self._request(PduType.STC_prepare, state_id=State.CONFIGURATION)
        self._await(State.PREPARED)
        self._request(PduType.STC_configure, state_id=State.PREPARED)
        self._await(State.CONFIGURED)
        return self.initialize(start_values)

    def _configure(self) -> None:
        res = self.desc.resolution
        self._request(PduType.CFG_time_res, numerator=res.numerator, denominator=res.denominator)
        local_ip, local_port = self.sock.getsockname()[:2]
        if self.inputs:
            self._request(PduType.CFG_scope, data_id=INPUT_DATA_ID, scope=Scope.Initialization_Run_NonRealTime)
            for pos, v in enumerate(self.inputs):
                self._request(
                    PduType.CFG_input,
                    data_id=INPUT_DATA_ID,
                    pos=pos,
                    target_vr=v.value_reference,
                    source_data_type=v.data_type,
                )
            self._request(
                PduType.CFG_source_network_information,
                data_id=INPUT_DATA_ID,
                transport_protocol=TransportProtocol.UDP_IPv4,
                port=self.slave[1],
                ip_address=pdus.ip_number(self.slave[0]),
            )
        if self.outputs:
            self._request(PduType.CFG_scope, data_id=OUTPUT_DATA_ID, scope=Scope.Initialization_Run_NonRealTime)
            for pos, v in enumerate(self.outputs):
                self._request(PduType.CFG_output, data_id=OUTPUT_DATA_ID, pos=pos, source_vr=v.value_reference)
            self._request(PduType.CFG_steps, steps=1, data_id=OUTPUT_DATA_ID)
            self._request(
                PduType.CFG_target_network_information,
                data_id=OUTPUT_DATA_ID,
                transport_protocol=TransportProtocol.UDP_IPv4,
                port=local_port,
                ip_address=pdus.ip_number(local_ip),
            )
        self._log_mode = self._ask_logging()
        for vr, value in self.parameters.items():
            parameter = self.desc.variable(vr)
            assert parameter is not None
            self._request(
                PduType.CFG_parameter,
                parameter_vr=vr,
                source_data_type=parameter.data_type,
                configuration=payload.encode([parameter.data_type], [value]),
            )

    def initialize(self, inputs: Sequence[Any] = ()) -> list[Any]:
        """One initialization loop (CONFIGURED -> INITIALIZED -> CONFIGURED) with `inputs`: the outputs."""
        self.send_inputs(inputs)
        self._request(PduType.STC_initialize, state_id=State.CONFIGURED)
        self._await(State.INITIALIZED)
        self._fresh = False
        self._request(PduType.STC_send_outputs, state_id=State.INITIALIZED)
        self._await(State.CONFIGURED)
        return self._take_outputs("the initial outputs")

    def run(self, start_time: int = 0) -> None:
        """STC_run twice: CONFIGURED -> SYNCHRONIZED -> RUNNING (SRT: the slave's clock starts)."""
        self._request(PduType.STC_run, state_id=State.CONFIGURED, start_time=start_time)
        self._await(State.SYNCHRONIZED, wait=self.timeout + max(0, start_time - clock.time()))
        self._request(PduType.STC_run, state_id=State.SYNCHRONIZED, start_time=0)
        self._await(State.RUNNING)

    def do_step(self, steps: int, inputs: Sequence[Any] = ()) -> list[Any]:
        """NRT: one step of `steps` time resolutions with `inputs`: the outputs the slave sends."""
        self.keep_alive()
        self.send_inputs(inputs)
        self._request(PduType.STC_do_step, state_id=State.RUNNING, steps=steps)
        self._await(State.COMPUTED)
        self._fresh = False
        self._request(PduType.STC_send_outputs, state_id=State.COMPUTED)
        self._await(State.RUNNING)
        return self._take_outputs(f"the outputs of STC_do_step at step {steps}")

    def peek(self) -> list[Any] | None:
        """SRT: the outputs received last, new or not (None before any), without taking them."""
        self._pump(0.0)
        if self.state in _ERROR_STATES:
            self._fail_state()
        return self._received

    def latest(self, wait: float = 0.0) -> list[Any] | None:
        """SRT: the outputs received last (waiting up to `wait` s for new ones; None if none yet new)."""
        self.keep_alive()
        end = clock.monotonic() + wait
        self._pump(0.0)
        while not self._fresh and clock.monotonic() < end:
            self._pump(end - clock.monotonic())
        if self.state in _ERROR_STATES:
            self._fail_state()
        if not self._fresh:
            return None
        self._fresh = False
        return self._received

    def send_inputs(self, values: Sequence[Any]) -> None:
        if not self.inputs:
            return
        types = self._in_types
        body = payload.encode(types, [payload.cast(t, x) for t, x in zip(types, values)])
        self._send(make(PduType.DAT_input_output, pdu_seq_id=self._data_seq, data_id=INPUT_DATA_ID, payload=body))
        self._data_seq = (self._data_seq + 1) & 0xFFFF

    def stop(self) -> None:
        """STC_stop from where the slave is, then STC_deregister (errors of a slave gone are swallowed)."""
        try:
            if self.state not in (State.ALIVE, State.CONFIGURATION, State.STOPPED, *_ERROR_STATES):
                self._request(PduType.STC_stop, state_id=self.state)
                self._await(State.STOPPED)
            if self.state in (State.CONFIGURATION, State.STOPPED, State.ERROR_RESOLVED):
                self._request(PduType.STC_deregister, state_id=self.state)
                self._await(State.ALIVE)
        finally:
            self.registered = False

    def close(self) -> None:
        self._selector.close()
        self.sock.close()

    def keep_alive(self) -> None:
        """INF_state, if the slave monitors a heartbeat and half of its interval has passed."""
        if self.desc.heartbeat is None or not self.desc.can("canMonitorHeartbeat"):
            return
        if clock.monotonic() - self._beat >= float(self.desc.heartbeat) / 2:
            reply = self._request(PduType.INF_state, answer=PduType.RSP_state_ack)
            self.state = State(reply["state_id"])

    def error_code(self) -> Error:
        """The slave's error (INF_error), or NONE if it cannot say."""
        try:
            reply = self._request(PduType.INF_error, answer=PduType.RSP_error_ack)
            return Error(reply["error_code"])
        except (SlaveFailure, ValueError):
            return Error.NONE

    # -- the wire ----------------------------------------------------------------------------------
    def _send(self, pdu: Pdu) -> None:
        try:
            self.sock.send(pdu.encode())
        except ConnectionRefusedError:  # an earlier datagram found no one listening
            pass

    def _request(self, kind: PduType, answer: PduType = PduType.RSP_ack, **fields: Any) -> Pdu:
        self._seq = (self._seq + 1) & 0xFFFF
        request = make(kind, pdu_seq_id=self._seq, receiver=self.slave_id, **fields)
        self._send(request)
        self._beat = clock.monotonic()
        end = clock.monotonic() + self.timeout
        while True:
            left = end - clock.monotonic()
            if left <= 0:
                raise SlaveTimeout(self._describe(f"did not answer {kind.name} within {self.timeout:g} s"))
            reply = self._pump(left, seq=self._seq)
            if reply is None:
                continue
            if reply.type_id == PduType.RSP_nack:
                code = _error(reply["error_code"])
                raise SlaveFailure(self._describe(f"refused {kind.name}: RSP_nack {code}"))
            if reply.type_id == answer:
                return reply

    def _pump(self, wait: float, seq: int | None = None) -> Pdu | None:
        """Take what has arrived (waiting up to `wait` s for something): notifications and data
        are kept; the response to request `seq`, if among them, is returned."""
        found, took = None, False
        for _ in range(1000):
            try:
                data = self.sock.recv(65536)
            except BlockingIOError:  # drained: back to the caller once anything came, else wait for it
                if found is not None or took or not self._selector.select(max(0.0, wait)):
                    return found
                continue
            except ConnectionRefusedError:  # nothing listens at the slave's address (ICMP unreachable)
                raise SlaveTimeout(self._describe("is not there: nothing listens at its address")) from None
            took = True
            try:
                pdu = pdus.decode(data)
            except PduError:
                continue
            if pdu.type_id == PduType.NTF_state_changed:
                self.state = State(pdu["state_id"]) if pdu["state_id"] in State._value2member_map_ else self.state
            elif pdu.type_id == PduType.NTF_log:
                entry = pdu["time"].to_bytes(8, "little", signed=True) + bytes([pdu["template_id"]]) + pdu["payload"]
                texts = logs.entries(entry, self.desc.log_templates)
                self.last_entry = texts[-1] if texts else self.last_entry
            elif pdu.type_id == PduType.DAT_input_output and pdu["data_id"] == OUTPUT_DATA_ID:
                try:
                    self._received = payload.decode(self._out_types, pdu["payload"])
                    self._fresh = True
                except ValueError:
                    continue
            elif "resp_seq_id" in pdu.fields and pdu["resp_seq_id"] == seq:
                found = pdu
        return found

    def _await(self, state: State, wait: float | None = None) -> None:
        end = clock.monotonic() + (self.timeout if wait is None else wait)
        while self.state != state:
            if self.state in _ERROR_STATES:
                self._fail_state()
            left = end - clock.monotonic()
            if left <= 0:
                raise SlaveTimeout(self._describe(f"did not reach {state.name} within {self.timeout:g} s"))
            self._pump(left)

    def _fail_state(self) -> None:
        code = self.error_code()
        self.last_log_entry()
        raise SlaveFailure(self._describe(f"went to {self.state.name} (error {code.name})"))

    def _ask_logging(self) -> int:
        """Ask the slave to keep its errors and warnings for INF_log (on request, 1), else to send
        them as they come (on notification, 2: DCPLib's slaves abort on it, so it comes second);
        0 where it offers neither."""
        for mode, flag in ((1, "canProvideLogOnRequest"), (2, "canProvideLogOnNotification")):
            if not (self.desc.can(flag) and self.desc.log_categories):
                continue
            try:
                for category in self.desc.log_categories:
                    self._request(PduType.CFG_logging, log_category=category, log_level=2, log_mode=mode)
                return mode
            except SlaveTimeout:
                raise
            except SlaveFailure:  # refused: the next way, if any
                continue
        return 0

    def last_log_entry(self) -> str:
        """The newest log entry of the slave, as text, or '': the last one it sent (on
        notification), else the newest it kept (INF_log of each category, where its state takes it)."""
        if self.last_entry or self._log_mode != 1 or not allowed(self.state, PduType.INF_log):
            return self.last_entry
        newest = ""
        for category in self.desc.log_categories:
            try:
                reply = self._request(
                    PduType.INF_log, answer=PduType.RSP_log_ack, log_category=category, log_max_num=255
                )
            except SlaveFailure:
                return newest
            texts = logs.entries(reply["log_entries"], self.desc.log_templates)
            newest = texts[-1] if texts else newest
        self.last_entry = newest or self.last_entry
        return self.last_entry

    def _take_outputs(self, what: str) -> list[Any]:
        end = clock.monotonic() + self.timeout
        while not self._fresh:
            left = end - clock.monotonic()
            if left <= 0:
                raise SlaveTimeout(self._describe(f"did not send {what} within {self.timeout:g} s"))
            self._pump(left)
        self._fresh = False
        assert self._received is not None
        return self._received

    def _describe(self, what: str) -> str:
        said = f"; its last log entry: {self.last_entry}" if self.last_entry else ""
        return (
            f"the DCP slave {self.desc.name!r} at udp://{self.slave[0]}:{self.slave[1]} (last in state "
            f"{self.state.name}) {what}{said}"
        )


def _error(code: int) -> str:
    try:
        return Error(code).name
    except ValueError:
        return f"0x{code:04X}"


def steps_of(step_size: float, resolution: Fraction) -> int:
    """The whole number of time resolutions in a step (ValueError where it is not whole)."""
    steps = Fraction(step_size).limit_denominator(10**9) / resolution
    if steps.denominator != 1 or steps <= 0:
        raise ValueError(
            f"a step of {step_size:.9g} s is not a whole number of the slave's time resolution "
            f"({resolution} s): give a step that is"
        )
    return int(steps)
