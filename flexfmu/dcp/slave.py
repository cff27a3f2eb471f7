"""A DCP 1.0 slave's protocol engine, without sockets (server.py puts it on UDP): the state machine
(states.py), the configuration a master sends, and the stepping of what it serves (unit.py).

The rules it keeps:
- every request of the master is answered: RSP_ack, or RSP_nack with the error code and the
  sequence id expected (a PDU it cannot decode, of an unknown type, with the wrong state_id or
  sequence id, not allowed in its state, with a value it cannot take, or from another master);
  INF_state by RSP_state_ack, INF_error by RSP_error_ack; every state change is notified
  (NTF_state_changed);
- a step of NRT (STC_do_step) and of SRT (each period of its clock): the outputs of the step's start
  are computed from the inputs received (direct feedthrough kept), kept for sending, and the unit
  then advances over the step; in NRT STC_send_outputs sends them, in SRT they go at once;
- a failing unit, or a heartbeat missed (with canMonitorHeartbeat and a <Heartbeat>), takes it to
  ERROR_HANDLING and ERROR_RESOLVED; a master that stays silent for another heartbeat interval
  after that is forgotten, and the slave is ALIVE again.
"""

from __future__ import annotations

import time as clock
from collections.abc import Callable
from fractions import Fraction
from typing import Any

from . import payload, pdus
from .configuration import Address, Configuration
from .constants import DataType, Error, OpMode, PduType, Scope, State, TransportProtocol
from .description import SlaveDescription
from .logs import SlaveLog
from .pdus import Pdu, PduError, make
from .states import CARRY_STATE, allowed
from .unit import Unit

Outgoing = tuple[bytes, Address]


class Engine:
    """One slave's protocol engine for one master at a time: `receive` a datagram, `tick` the clock."""

    def __init__(
        self,
        desc: SlaveDescription,
        open_unit: Callable[[], Unit],
        log: Callable[[str], None] = lambda text: None,
        now: Callable[[], float] = clock.monotonic,
        wall: Callable[[], float] = clock.time,
    ):
        self.desc, self._open_unit, self._log, self._now, self._wall = desc, open_unit, log, now, wall
        self.state = State.ALIVE
        self.error = Error.NONE
        self.slave_id = 0
        self.master: Address | None = None
        self.op_mode = OpMode.NRT
        self.config = Configuration()
        self.unit: Unit | None = None
        self._last_seq = 0
        self._data_seq: dict[int, int] = {}
        self._out: list[Outgoing] = []
        self._heard = 0.0  # when the master was last heard (heartbeat)
        self._resolved_at: float | None = None
        self._time = 0.0  # the unit's time
        self._step_count = 0
        self._initialized = False
        self._held: dict[int, list[Any]] = {}  # data_id -> the outputs of the last step's start
        self._before_computing = State.SYNCHRONIZED
        self._next_tick: float | None = None  # SRT: when the next step is due (monotonic)
        self._srt_counters: dict[int, int] = {}
        self.steps_late = 0  # SRT steps that started after their time
        self.inputs_received = 0  # DAT_input_output PDUs taken
        self.last_log = ""  # the last thing logged: what a master is told of a failure
        self._journal = SlaveLog(desc.log_categories)

    def log(self, text: str, error: bool = False) -> None:
        self.last_log = text
        self._log(text)
        now = int(self._wall())
        to_master = self._journal.record(text, error, now, notify=self.master is not None)
        if to_master is not None and self.master is not None:  # on notification: NTF_log now
            template, body = to_master
            self._send(
                make(PduType.NTF_log, sender=self.slave_id, time=now, template_id=template, payload=body), self.master
            )

    def _logging(self, pdu: Pdu, peer: Address) -> Error:
        error = self._journal.configure(pdu["log_category"], pdu["log_level"], pdu["log_mode"])
        if error == Error.NONE:
            self._ack(pdu)
        return error

    def _log_request(self, pdu: Pdu, peer: Address) -> Error:
        if pdu["log_category"] not in self.desc.log_categories:
            return Error.INVALID_LOG_CATEGORY
        taken = self._journal.take(pdu["log_max_num"])
        self._send(
            make(PduType.RSP_log_ack, resp_seq_id=pdu["pdu_seq_id"], sender=self.slave_id, log_entries=taken), peer
        )
        return Error.NONE

    # -- what comes in -----------------------------------------------------------------------------
    def receive(self, data: bytes, peer: Address) -> list[Outgoing]:
        self._out = []
        try:
            pdu = pdus.decode(data)
        except PduError as e:
            self.log(f"refused a datagram from {peer[0]}:{peer[1]}: {e}")
            if e.type_id is not None and e.seq is not None and len(data) >= 4:
                self._nack(e.seq, e.error, peer)
            return self._out
        if pdu.type_id in (PduType.DAT_input_output, PduType.DAT_parameter):
            self._data(pdu)
            return self._out
        if pdu.type_id not in _REQUESTS:
            self.log(f"refused {pdu} from {peer[0]}:{peer[1]}: a slave takes no {pdu.type_id.name}")
            self._nack(pdu["resp_seq_id"] if "resp_seq_id" in pdu.fields else 0, Error.NOT_SUPPORTED_PDU, peer)
            return self._out
        self._request(pdu, peer)
        return self._out

    def _request(self, pdu: Pdu, peer: Address) -> None:
        seq, kind = pdu["pdu_seq_id"], pdu.type_id
        if self.state != State.ALIVE:
            if peer != self.master:
                self.log(f"refused {pdu} from {peer[0]}:{peer[1]}: the slave is registered with {self.master}")
                self._nack(seq, Error.PROTOCOL_ERROR_GENERIC, peer)
                return
            if pdu["receiver"] != self.slave_id:
                self.log(f"dropped {pdu}: it is for slave {pdu['receiver']}, this is slave {self.slave_id}")
                return
            self._heard = self._now()
            if seq != (self._last_seq + 1) & 0xFFFF:
                self._nack(seq, Error.INVALID_SEQUENCE_ID, peer)
                return
            self._last_seq = seq
        if not allowed(self.state, kind):
            self._nack(seq, Error.PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE, peer)
            return
        if kind in CARRY_STATE and pdu["state_id"] != self.state:
            self._nack(seq, Error.INVALID_STATE_ID, peer)
            return
        if kind == PduType.INF_state:
            self._send(make(PduType.RSP_state_ack, resp_seq_id=seq, sender=self._id(pdu), state_id=self.state), peer)
            return
        if kind == PduType.INF_error:
            self._send(make(PduType.RSP_error_ack, resp_seq_id=seq, sender=self.slave_id, error_code=self.error), peer)
            return
        error = _HANDLERS[kind](self, pdu, peer)
        if error != Error.NONE:
            self._nack(seq, error, peer, self._id(pdu))
        # an accepted request was acknowledged by its handler, before the state changes it makes

    def _id(self, pdu: Pdu) -> int:
        return int(pdu["receiver"]) if self.state == State.ALIVE else self.slave_id

    # -- replies -----------------------------------------------------------------------------------
    def _send(self, pdu: Pdu, to: Address) -> None:
        self._out.append((pdu.encode(), to))

    def _ack(self, pdu: Pdu) -> None:
        assert self.master is not None
        self._send(make(PduType.RSP_ack, resp_seq_id=pdu["pdu_seq_id"], sender=self.slave_id), self.master)

    def _nack(self, seq: int, error: Error, to: Address, sender: int | None = None) -> None:
        self.log(f"RSP_nack to PDU {seq}: {error.name}")
        expected = (self._last_seq + 1) & 0xFFFF if self.state != State.ALIVE else (seq + 1) & 0xFFFF
        sender = self.slave_id if sender is None else sender
        self._send(make(PduType.RSP_nack, resp_seq_id=seq, sender=sender, exp_seq_id=expected, error_code=error), to)

    def _enter(self, state: State) -> None:
        self.state = state
        if self.master is not None:
            self._send(make(PduType.NTF_state_changed, sender=self.slave_id, state_id=state), self.master)

    # -- state transitions --------------------------------------------------------------------------
    def _register(self, pdu: Pdu, peer: Address) -> Error:
        if pdu["slave_uuid"] != pdus.uuid_bytes(self.desc.uuid):
            return Error.INVALID_UUID
        try:
            mode = OpMode(pdu["op_mode"])
        except ValueError:
            return Error.INVALID_OP_MODE
        if mode not in self.desc.op_modes or mode == OpMode.HRT:
            return Error.INVALID_OP_MODE
        if pdu["major_version"] != 1:
            return Error.INVALID_MAJOR_VERSION
        if pdu["minor_version"] != 0:
            return Error.INVALID_MINOR_VERSION
        self.master, self.slave_id, self.op_mode = peer, pdu["receiver"], mode
        self._last_seq, self._heard, self.error = pdu["pdu_seq_id"], self._now(), Error.NONE
        self.config = Configuration()
        self._ack(pdu)
        self.log(f"registered with the master at {peer[0]}:{peer[1]} as slave {self.slave_id}, {mode.name}")
        self._enter(State.CONFIGURATION)
        return Error.NONE

    def _deregister(self, pdu: Pdu, peer: Address) -> Error:
        self._ack(pdu)
        self._enter(State.ALIVE)
        self._forget()
        return Error.NONE

    def _forget(self) -> None:
        self.close()
        self.master, self.slave_id, self.config = None, 0, Configuration()
        self._next_tick = None

    def _prepare(self, pdu: Pdu, peer: Address) -> Error:
        problem = self._incomplete()
        if problem != Error.NONE:
            return problem
        self._ack(pdu)
        self._enter(State.PREPARING)
        self._enter(State.PREPARED)
        return Error.NONE

    def _incomplete(self) -> Error:
        c = self.config
        for positions, error in (
            (c.inputs, Error.INCOMPLETE_CONFIG_GAP_INPUT_POS),
            (c.outputs, Error.INCOMPLETE_CONFIG_GAP_OUTPUT_POS),
        ):
            for by_pos in positions.values():
                if sorted(by_pos) != list(range(len(by_pos))):
                    return error
        if any(d not in c.source for d in c.inputs):
            return Error.INCOMPLETE_CONFIG_NW_INFO_INPUT
        if any(d not in c.target for d in c.outputs):
            return Error.INCOMPLETE_CONFIG_NW_INFO_OUTPUT
        if any(d not in c.steps for d in c.outputs):
            return Error.INCOMPLETE_CONFIG_STEPS
        if c.resolution is None:
            return Error.INCOMPLETE_CONFIG_TIME_RESOLUTION
        return Error.NONE

    def _configure(self, pdu: Pdu, peer: Address) -> Error:
        self._ack(pdu)
        self._enter(State.CONFIGURING)
        self.close()
        try:
            self.unit = self._open_unit()
            self.unit.set(self.config.parameters)
        except Exception as e:
            self._fail(f"could not make the unit: {type(e).__name__}: {e}")
            return Error.NONE
        self._time, self._step_count, self._initialized, self._held = 0.0, 0, False, {}
        self._data_seq = {}
        self._enter(State.CONFIGURED)
        return Error.NONE

    def _initialize(self, pdu: Pdu, peer: Address) -> Error:
        self._ack(pdu)
        self._enter(State.INITIALIZING)
        assert self.unit is not None
        try:
            if not self._initialized:
                self.unit.initialize(self._time)
                self._initialized = True
            else:
                self.unit.update_outputs(self._time)
            self._hold(self._in_scope(Scope.Initialization))
        except Exception as e:
            self._fail(f"initialization failed: {type(e).__name__}: {e}")
            return Error.NONE
        self._enter(State.INITIALIZED)
        return Error.NONE

    def _run(self, pdu: Pdu, peer: Address) -> Error:
        start = pdu["start_time"]
        if self.op_mode == OpMode.SRT and start > 0 and start < int(self._wall()):
            return Error.INVALID_START_TIME
        self._ack(pdu)
        if self.state == State.CONFIGURED:
            if not self._start_unit():
                return Error.NONE
            self._enter(State.SYNCHRONIZING)
            if self.op_mode == OpMode.NRT:
                self._enter(State.SYNCHRONIZED)
            else:  # the first step at start_time (0: now), then SYNCHRONIZED
                wait = max(0.0, start - self._wall()) if start > 0 else 0.0
                self._next_tick = self._now() + wait
                self._srt_counters = {d: 1 for d in self._in_scope(Scope.Run_NonRealTime)}
        else:  # SYNCHRONIZED
            self._enter(State.RUNNING)
        return Error.NONE

    def _start_unit(self) -> bool:
        assert self.unit is not None
        if not self._initialized:
            try:
                self.unit.initialize(self._time)
                self._initialized = True
            except Exception as e:
                self._fail(f"initialization failed: {type(e).__name__}: {e}")
                return False
        return True

    def _do_step(self, pdu: Pdu, peer: Address) -> Error:
        if self.op_mode != OpMode.NRT:
            return Error.NOT_SUPPORTED_PDU
        steps = pdu["steps"]
        low, high = self.desc.nrt_steps
        if not low <= steps <= high and not self.desc.can("canHandleVariableSteps"):
            return Error.INVALID_STEPS
        if steps == 0:
            return Error.INVALID_STEPS
        self._ack(pdu)
        self._before_computing = self.state
        self._enter(State.COMPUTING)
        if self._compute(steps, self._in_scope(Scope.Run_NonRealTime)):
            self._enter(State.COMPUTED)
        return Error.NONE

    def _compute(self, steps: int, data_ids: list[int]) -> bool:
        """One step of `steps` time resolutions: the outputs of its start kept, then the unit advanced."""
        assert self.unit is not None and self.config.resolution is not None
        h = float(steps * self.config.resolution)
        try:
            self.unit.update_outputs(self._time)
            self._hold(data_ids)
            self.unit.step(self._time, h)
        except Exception as e:
            self._fail(f"the step from t={self._time:.9g} s failed: {type(e).__name__}: {e}")
            return False
        self._step_count += steps
        self._time = float(self._step_count * self.config.resolution)
        return True

    def _send_outputs(self, pdu: Pdu, peer: Address) -> Error:
        self._ack(pdu)
        if self.state == State.INITIALIZED:
            self._enter(State.SENDING_I)
            self._emit(self._in_scope(Scope.Initialization))
            self._enter(State.CONFIGURED)
        else:
            self._enter(State.SENDING_D)
            self._emit(self._in_scope(Scope.Run_NonRealTime))
            self._enter(self._before_computing)
        return Error.NONE

    def _stop(self, pdu: Pdu, peer: Address) -> Error:
        self._ack(pdu)
        self._next_tick = None
        late = f", {self.steps_late} of them late" if self.op_mode == OpMode.SRT else ""
        self.log(
            f"stopped at t={self._time:.9g} s after {self._step_count} steps{late}; "
            f"{self.inputs_received} input PDUs taken"
        )
        self._enter(State.STOPPING)
        self._enter(State.STOPPED)
        return Error.NONE

    def _reset(self, pdu: Pdu, peer: Address) -> Error:
        if not self.desc.can("canHandleReset"):
            return Error.NOT_SUPPORTED_PDU
        self._ack(pdu)
        self.close()
        self.config, self.error, self._resolved_at = Configuration(), Error.NONE, None
        self._enter(State.CONFIGURATION)
        return Error.NONE

    # -- configuration ------------------------------------------------------------------------------
    def _time_res(self, pdu: Pdu, peer: Address) -> Error:
        res = Fraction(pdu["numerator"], pdu["denominator"]) if pdu["denominator"] else None
        if res is None or res <= 0 or (self.desc.resolution_fixed and res != self.desc.resolution):
            return Error.INVALID_TIME_RESOLUTION
        self.config.resolution = res
        self._ack(pdu)
        return Error.NONE

    def _steps(self, pdu: Pdu, peer: Address) -> Error:
        if pdu["steps"] == 0:
            return Error.INVALID_STEPS
        self.config.steps[pdu["data_id"]] = pdu["steps"]
        self._ack(pdu)
        return Error.NONE

    def _typed(self, vr: int, causality: str, source_type: int) -> tuple[int, DataType] | Error:
        """(value reference, source data type) of a CFG_input or CFG_parameter, or why not."""
        v = self.desc.variable(vr)
        if v is None or v.causality != causality:
            return Error.INVALID_VALUE_REFERENCE
        try:
            source = DataType(source_type)
        except ValueError:
            return Error.INVALID_SOURCE_DATA_TYPE
        if not payload.castable(source, v.data_type):
            return Error.INVALID_SOURCE_DATA_TYPE
        return v.value_reference, source

    def _input(self, pdu: Pdu, peer: Address) -> Error:
        typed = self._typed(pdu["target_vr"], "input", pdu["source_data_type"])
        if isinstance(typed, Error):
            return typed
        self.config.inputs.setdefault(pdu["data_id"], {})[pdu["pos"]] = typed
        self._ack(pdu)
        return Error.NONE

    def _output(self, pdu: Pdu, peer: Address) -> Error:
        v = self.desc.variable(pdu["source_vr"])
        if v is None or v.causality != "output":
            return Error.INVALID_VALUE_REFERENCE
        self.config.outputs.setdefault(pdu["data_id"], {})[pdu["pos"]] = v.value_reference
        self._ack(pdu)
        return Error.NONE

    def _clear(self, pdu: Pdu, peer: Address) -> Error:
        self.config = Configuration()
        self._ack(pdu)
        return Error.NONE

    def _network(self, pdu: Pdu, peer: Address) -> Error:
        if pdu["transport_protocol"] != TransportProtocol.UDP_IPv4:
            return Error.INVALID_TRANSPORT_PROTOCOL
        port, ip = pdu["port"], pdus.ip_text(pdu["ip_address"])
        if pdu.type_id == PduType.CFG_target_network_information:
            if port == 0:
                return Error.INVALID_NETWORK_INFORMATION
            self.config.target[pdu["data_id"]] = (ip, port)
        else:
            low, high = self.desc.data_ports
            if port != self.desc.port and not low <= port <= high:
                return Error.INVALID_NETWORK_INFORMATION
            self.config.source[pdu["data_id"]] = port
        self._ack(pdu)
        return Error.NONE

    def _parameter(self, pdu: Pdu, peer: Address) -> Error:
        typed = self._typed(pdu["parameter_vr"], "parameter", pdu["source_data_type"])
        if isinstance(typed, Error):
            return typed
        vr, source = typed
        try:
            (value,) = payload.decode([source], pdu["configuration"])
        except ValueError:
            return Error.INVALID_LENGTH
        self.config.parameters[vr] = value
        self._ack(pdu)
        return Error.NONE

    def _scope(self, pdu: Pdu, peer: Address) -> Error:
        try:
            self.config.scope[pdu["data_id"]] = Scope(pdu["scope"])
        except ValueError:
            return Error.INVALID_SCOPE
        self._ack(pdu)
        return Error.NONE

    def _unsupported(self, pdu: Pdu, peer: Address) -> Error:
        return Error.NOT_SUPPORTED_PDU

    # -- data ---------------------------------------------------------------------------------------
    def _data(self, pdu: Pdu) -> None:
        if pdu.type_id != PduType.DAT_input_output or not allowed(self.state, pdu.type_id):
            return
        data_id = pdu["data_id"]
        by_pos = self.config.inputs.get(data_id)
        if by_pos is None or self.unit is None:
            self.log(f"dropped DAT_input_output of data_id {data_id}: no input is configured for it")
            return
        order = [by_pos[i] for i in range(len(by_pos))]
        try:
            values = payload.decode([t for _, t in order], pdu["payload"])
        except ValueError as e:
            self.log(f"dropped DAT_input_output of data_id {data_id}: {e}")
            return
        self.inputs_received += 1
        try:
            self.unit.set({vr: value for (vr, _), value in zip(order, values)})
        except Exception as e:
            self._fail(f"setting the inputs of data_id {data_id} failed: {type(e).__name__}: {e}")

    def _in_scope(self, wanted: Scope) -> list[int]:
        return [
            d
            for d in sorted(self.config.outputs)
            if self.config.scope.get(d, Scope.Initialization_Run_NonRealTime)
            in (wanted, Scope.Initialization_Run_NonRealTime)
        ]

    def _hold(self, data_ids: list[int]) -> None:
        assert self.unit is not None
        for d in data_ids:
            by_pos = self.config.outputs[d]
            self._held[d] = self.unit.get(by_pos[i] for i in range(len(by_pos)))

    def _emit(self, data_ids: list[int]) -> None:
        for d in data_ids:
            if d not in self._held:
                continue
            by_pos = self.config.outputs[d]
            types = [self._type(by_pos[i]) for i in range(len(by_pos))]
            seq = self._data_seq.get(d, 0)
            self._data_seq[d] = (seq + 1) & 0xFFFF
            body = payload.encode(types, self._held[d])
            self._send(make(PduType.DAT_input_output, pdu_seq_id=seq, data_id=d, payload=body), self.config.target[d])

    def _type(self, vr: int) -> DataType:
        v = self.desc.variable(vr)
        assert v is not None
        return v.data_type

    # -- the clock ----------------------------------------------------------------------------------
    def deadline(self) -> float | None:
        """When `tick` has something to do next (monotonic seconds), or None."""
        times = [t for t in (self._next_tick, self._heartbeat_deadline()) if t is not None]
        return min(times) if times else None

    def _heartbeat_deadline(self) -> float | None:
        if self.desc.heartbeat is None or not self.desc.can("canMonitorHeartbeat") or self.state == State.ALIVE:
            return None
        interval = float(self.desc.heartbeat)
        if self.state == State.ERROR_RESOLVED and self._resolved_at is not None:
            return max(self._heard, self._resolved_at) + interval
        if self.state in (State.ERROR_HANDLING, State.ERROR_RESOLVED):
            return None
        return self._heard + interval

    def tick(self) -> list[Outgoing]:
        self._out = []
        now = self._now()
        beat = self._heartbeat_deadline()
        if beat is not None and now >= beat:
            if self.state == State.ERROR_RESOLVED:
                self.log("the master stayed silent after the missed heartbeat: deregistered, ALIVE again")
                self._enter(State.ALIVE)
                self._forget()
                return self._out
            self.error = Error.PROTOCOL_ERROR_HEARTBEAT_MISSED
            self._fail(
                "heartbeat missed: no PDU of the master within the MaximumPeriodicInterval",
                Error.PROTOCOL_ERROR_HEARTBEAT_MISSED,
            )
            return self._out
        if self._next_tick is not None and now >= self._next_tick:
            self._srt_step(now)
        return self._out

    def _srt_step(self, now: float) -> None:
        assert self.config.resolution is not None
        if now - self._next_tick > float(self.config.resolution):  # type: ignore[operator]
            self.steps_late += 1
        due = [d for d, n in self._srt_counters.items() if n == 1]
        if not self._compute(1, due):
            return
        self._emit(due)
        for d in self._srt_counters:
            n = self._srt_counters[d] - 1
            self._srt_counters[d] = n if n > 0 else self.config.steps.get(d, 1)
        self._next_tick = (self._next_tick or now) + float(self.config.resolution)
        if self.state == State.SYNCHRONIZING:
            self._enter(State.SYNCHRONIZED)

    # -- failure ------------------------------------------------------------------------------------
    def _fail(self, why: str, error: Error = Error.PROTOCOL_ERROR_GENERIC) -> None:
        self.error = error
        self.log(why, error=True)
        self._next_tick = None
        self._enter(State.ERROR_HANDLING)
        self.close()
        self._resolved_at = self._now()
        self._enter(State.ERROR_RESOLVED)

    def close(self) -> None:
        """Close what it serves (the unit), if it is open. Never raises: a failure is logged."""
        if self.unit is not None:
            unit, self.unit = self.unit, None
            try:
                unit.close()
            except Exception as e:
                self.log(f"closing {unit.name} failed: {type(e).__name__}: {e}")


_HANDLERS: dict[PduType, Callable[[Engine, Pdu, Address], Error]] = {
    PduType.STC_register: Engine._register,
    PduType.STC_deregister: Engine._deregister,
    PduType.STC_prepare: Engine._prepare,
    PduType.STC_configure: Engine._configure,
    PduType.STC_initialize: Engine._initialize,
    PduType.STC_run: Engine._run,
    PduType.STC_do_step: Engine._do_step,
    PduType.STC_send_outputs: Engine._send_outputs,
    PduType.STC_stop: Engine._stop,
    PduType.STC_reset: Engine._reset,
    PduType.CFG_time_res: Engine._time_res,
    PduType.CFG_steps: Engine._steps,
    PduType.CFG_input: Engine._input,
    PduType.CFG_output: Engine._output,
    PduType.CFG_clear: Engine._clear,
    PduType.CFG_target_network_information: Engine._network,
    PduType.CFG_source_network_information: Engine._network,
    PduType.CFG_parameter: Engine._parameter,
    PduType.CFG_tunable_parameter: Engine._unsupported,
    PduType.CFG_param_network_information: Engine._unsupported,
    PduType.CFG_logging: Engine._logging,
    PduType.CFG_scope: Engine._scope,
    PduType.INF_log: Engine._log_request,
}

# every request of a master: those a handler answers, and the two answered in _request itself
_REQUESTS = {*_HANDLERS, PduType.INF_state, PduType.INF_error}
