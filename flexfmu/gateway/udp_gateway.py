"""UdpGateway: stands in for any component by exchanging its inputs and outputs over UDP with an
outside process: a hardware rig, or `flexfmu device` serving one of our models.

Generic signals: inputs u_1..u_4 go to the device, outputs y_1..y_4 come back; `input_signals` and
`output_signals` name the device's variables they stand for (empty: the device's own order). At initialization the gateway sends `device_parameters` (INIT) and
takes the device's initial outputs. Reading the outputs after new inputs asks the device for the
outputs at that instant (OUTPUTS), so a device with direct feedthrough keeps it; a step sends the
held inputs and the step (STEP). Saving the gateway's state asks the device to keep its own
(SAVE) and restoring returns to it (RESTORE). The datagrams are in flexfmu/gateway/protocol.py.

A reply that does not arrive within `timeout` is counted in `lost` and handled by `policy`: "hold"
keeps the last outputs and goes on; "discard" fails the step (fmi2Discard). Replies to older
requests are dropped. Nothing waits longer than `timeout` per request: the run never hangs.

Only the device can answer: the socket is connected to its address and port (the kernel drops
datagrams from anyone else, and the source address is that of the interface that reaches the
device), each INIT starts a session of a random 64-bit number and a random first sequence number,
and a reply must carry both. With a shared key (`key_file`, else GATEWAY_KEY_VARIABLE) every
datagram is authenticated with HMAC-SHA256 both ways: for a device on a real network.
"""

from __future__ import annotations

import secrets
import socket
from typing import Any

from ..model import Model, StepDiscarded
from ..variables import Variable
from . import protocol
from .link import check_link, chosen_signals

N = 4
GATEWAY_KEY_VARIABLE = "FLEXFMU_GATEWAY_KEY"
_INPUTS = tuple(f"u_{i}" for i in range(1, N + 1))


class DeviceTimeout(StepDiscarded):
    """The device did not answer in time (a step fails with fmi2Discard)."""


class UdpGateway(Model):
    """Exchanges four inputs and four outputs with a device over UDP (hardware in the loop)."""

    variables = (
        Variable("device_address", "parameter", "127.0.0.1", description="IP address of the device"),
        Variable("device_port", "parameter", 50600, "", "UDP port of the device"),
        Variable("timeout", "parameter", 0.05, "s", "Longest wait for a reply"),
        Variable(
            "policy", "parameter", "hold", description="On a lost reply: 'hold' the outputs or 'discard' the step"
        ),
        Variable("device_parameters", "parameter", "", description="'name=value;...' sent to the device at start"),
        Variable(
            "input_signals",
            "parameter",
            "",
            description="device inputs fed by u_1.., comma-separated ('' = the device's order)",
        ),
        Variable(
            "output_signals",
            "parameter",
            "",
            description="device outputs returned in y_1.., comma-separated ('' = the device's order)",
        ),
        Variable(
            "key_file",
            "parameter",
            "",
            description="File holding the key shared with the device ('': $FLEXFMU_GATEWAY_KEY, else none)",
        ),
        *(Variable(f"u_{i}", "input", 0.0, "", f"Signal {i} to the device") for i in range(1, N + 1)),
        *(
            Variable(f"y_{i}", "output", 0.0, "", f"Signal {i} from the device", depends_on=_INPUTS)
            for i in range(1, N + 1)
        ),
        Variable("lost", "output", 0, "", "Replies lost or late so far", depends_on=_INPUTS),
    )

    def initialize(self, start_time: float) -> None:
        check_link(self.policy, self.timeout)
        for name in ("input_signals", "output_signals"):
            chosen_signals(self, name, N)
        self._key = protocol.load_key(self.key_file, GATEWAY_KEY_VARIABLE)
        if getattr(self, "_sock", None) is None:
            self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:  # replies from the device only; the kernel picks the interface that reaches it
            self._sock.connect((self.device_address, int(self.device_port)))
        except OSError as e:
            raise ValueError(f"device {self.device_address}:{self.device_port}: {e.strerror or e}") from None
        self._sock.settimeout(self.timeout)
        self._session = secrets.randbits(64)
        self._seq = secrets.randbits(31)  # unpredictable: a reply cannot be forged by counting
        self._failure: DeviceTimeout | None = None
        self._answered: tuple | None = None
        reply = self._ask(
            protocol.Datagram(
                protocol.INIT,
                0,
                start_time,
                text="\n".join((self.device_parameters, self.input_signals, self.output_signals)),
            )
        )
        if reply is None:
            raise DeviceTimeout(
                f"no device answered at {self.device_address}:{self.device_port} within "
                f"{self.timeout:g} s: start it first (e.g. flexfmu device sensor --port "
                f"{self.device_port})"
            )
        self._take(reply)

    def _ask(self, request: protocol.Datagram) -> protocol.Datagram | None:
        self._seq += 1
        request = protocol.Datagram(
            request.kind, self._seq, request.time, request.value, request.values, request.text, self._session
        )
        try:
            self._sock.send(request.encode(self._key))
        except ConnectionRefusedError:  # an earlier request found no one listening
            return None
        refused = None
        while True:
            try:
                data = self._sock.recv(65536)
            except (TimeoutError, ConnectionRefusedError):
                if refused is not None:  # the device answered, and not in a way that can be trusted
                    raise RuntimeError(
                        f"the device at {self.device_address}:{self.device_port} answered, but {refused}: "
                        "give the gateway (key_file or $FLEXFMU_GATEWAY_KEY) and the device the same "
                        "key, or neither"
                    ) from None
                return None
            try:
                reply = protocol.decode(data, self._key)
            except protocol.Refused as e:
                refused = str(e)
                continue
            if reply.session == self._session and reply.seq == self._seq:
                if reply.kind == protocol.ERROR:
                    raise RuntimeError(f"the device at {self.device_address}:{self.device_port} refused: {reply.text}")
                return reply
            # a late reply to an earlier request: dropped, and we keep waiting for ours

    def _take(self, reply: protocol.Datagram) -> None:
        for i, v in enumerate(reply.values[:N], start=1):
            setattr(self, f"y_{i}", float(v))

    def _inputs(self) -> tuple[float, ...]:
        return tuple(float(getattr(self, n)) for n in _INPUTS)

    def _lost(self, what: str, time: float) -> DeviceTimeout | None:
        """Count a lost reply; under 'discard' return the error that fails the step."""
        self.lost += 1
        if self.policy == "hold":
            if self.lost == 1:
                self.warn(
                    f"the device at {self.device_address}:{self.device_port} did not answer the {what} at "
                    f"t={time:.6g} s within {self.timeout:g} s: policy 'hold' keeps its last outputs from "
                    "now on, and the output 'lost' counts the replies missing (warned once)"
                )
            return None
        return DeviceTimeout(
            f"the device at {self.device_address}:{self.device_port} did not answer the {what} "
            f"at t={time:.6g} s within {self.timeout:g} s (policy 'discard')"
        )

    def update_outputs(self, time: float) -> None:
        key = (time, self._inputs())
        if self._answered == key:
            return
        self._answered = key
        reply = self._ask(protocol.Datagram(protocol.OUTPUTS, 0, time, values=key[1]))
        if reply is None:
            self._failure = self._lost("request for outputs", time)  # raised by the step: a get cannot discard
        else:
            self._take(reply)

    def step(self, time: float, step_size: float) -> None:
        self.update_outputs(time)
        failure, self._failure = self._failure, None
        if failure is None and self._ask(protocol.Datagram(protocol.STEP, 0, time, step_size, self._inputs())) is None:
            failure = self._lost("step", time)
        if failure is not None:
            raise failure
        self._answered = None

    def get_state(self) -> dict[str, Any]:
        # the socket is the gateway's link, not its state; the device keeps its own state under a token
        reply = self._ask(protocol.Datagram(protocol.SAVE, 0))
        if reply is None:
            raise DeviceTimeout(f"the device at {self.device_address}:{self.device_port} did not save its state")
        sock, key = self.__dict__.pop("_sock", None), self.__dict__.pop("_key", None)
        try:
            state = super().get_state()  # without the key: a state may be written to disk
        finally:
            self._sock, self._key = sock, key
        state["_device_token"] = reply.values[0]
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        sock, key = getattr(self, "_sock", None), getattr(self, "_key", None)
        seq = getattr(self, "_seq", 0)
        super().set_state(state)
        self._sock, self._key, self._seq = sock, key, max(seq, self._seq)  # type: ignore[assignment]  # None until the first connect
        if self._ask(protocol.Datagram(protocol.RESTORE, 0, value=state["_device_token"])) is None:
            raise DeviceTimeout(f"the device at {self.device_address}:{self.device_port} did not restore its state")
