"""`flexfmu device MODEL --port P`: serve one of flexfmu's models over UDP the way a rig would
answer a UdpGateway (protocol.py). The model's inputs take u_1.., its Real outputs give y_1.., in
declaration order. Each client (address and port) gets its own model instance; INIT starts a new
session of it.

What a client may ask is bounded, and every refusal is an ERROR reply: a request of another session
or one that is not newer than the last (a replay, a duplicate, one out of order); a STEP that does
not start where the last one ended, or whose size is not finite and positive or exceeds `max_step`;
more than `max_saves` saved states; more than `max_clients` clients (those idle for `idle_timeout`
are dropped first). With a key (DEVICE_KEY_VARIABLE or --key-file) every datagram must be
authenticated under it.
"""

from __future__ import annotations

import ipaddress
import math
import socket
import subprocess
import sys
import time as clock
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .. import models
from ..model import Model
from . import protocol

DEVICE_KEY_VARIABLE = "FLEXFMU_DEVICE_KEY"


@dataclass(frozen=True)
class Limits:
    max_step: float = 1.0  # s, the longest STEP
    max_saves: int = 16  # saved states per client
    max_clients: int = 64
    idle_timeout: float = 300.0  # s without a datagram, after which a client is dropped


def _model_class(name: str) -> type[Model]:
    for cls_name in models.__all__:
        if cls_name.lower() == name.lower().replace("_", ""):
            return getattr(models, cls_name)
    from ..importer.errors import InputError, Problem

    raise InputError(
        Problem("command line", "MODEL", f"no model {name!r}", f"give one of: {', '.join(models.__all__)}")
    )


class Device:
    def __init__(self, model: str, limits: Limits = Limits()):
        self.cls = _model_class(model)
        self.limits = limits
        self.inputs, self.outputs = self._declared("input"), self._declared("output")
        self.model: Model | None = None
        self.saved: dict[int, tuple[dict[str, Any], float]] = {}
        self.time = 0.0
        self.session: int | None = None
        self.last_seq = -1
        self.seen = clock.monotonic()

    def _declared(self, causality: str) -> list:
        return [
            v
            for v in self.cls.variables
            if v.causality == causality and (causality == "input" or v.type_name == "Real")
        ]

    def _signals(self, names: str, causality: str) -> list:
        known = {v.name: v for v in self._declared(causality)}
        chosen = [x.strip() for x in names.split(",") if x.strip()]
        for name in chosen:
            if name not in known:
                raise ValueError(
                    f"{self.cls.__name__} has no {causality} {name!r}; its {causality}s: {', '.join(known)}"
                )
        return [known[n] for n in chosen]

    def _set_inputs(self, values: tuple[float, ...]) -> None:
        for v, x in zip(self.inputs, values):
            setattr(self.model, v.name, v.start.__class__(x))

    def _outputs(self) -> tuple[float, ...]:
        return tuple(float(getattr(self.model, v.name)) for v in self.outputs)

    def handle(self, d: protocol.Datagram) -> protocol.Datagram:
        """The reply to `d` (ValueError, RuntimeError: the refusal, sent as ERROR)."""
        self.seen = clock.monotonic()
        if d.kind != protocol.INIT:
            if self.session is None or d.session != self.session:
                raise RuntimeError("no such session: send INIT first")
            if d.seq <= self.last_seq:
                raise RuntimeError(
                    f"request {d.seq} is not newer than the last one ({self.last_seq}): "
                    "replayed, duplicated or out of order"
                )
        reply = self._answer(d)
        self.session, self.last_seq = d.session, d.seq
        return protocol.Datagram(reply.kind, d.seq, reply.time, reply.value, reply.values, reply.text, d.session)

    def _answer(self, d: protocol.Datagram) -> protocol.Datagram:
        if not (math.isfinite(d.time) and math.isfinite(d.value)):
            raise ValueError(f"time {d.time!r} and value {d.value!r} must be finite")
        if d.kind == protocol.INIT:
            parameters, inputs, outputs = (d.text.split("\n") + ["", ""])[:3]
            self.inputs = self._signals(inputs, "input") if inputs.strip() else self._declared("input")
            self.outputs = self._signals(outputs, "output") if outputs.strip() else self._declared("output")
            self.model = self.cls()
            for item in filter(None, (x.strip() for x in parameters.split(";"))):
                name, _, value = item.partition("=")
                v = self.cls.variable(name.strip())
                setattr(
                    self.model,
                    v.name,
                    v.start.__class__(value)
                    if not isinstance(v.start, bool)
                    else value.strip().lower() in ("1", "true"),
                )
            self.saved.clear()
            self.time = d.time
            self.model.initialize(d.time)
            return protocol.Datagram(protocol.REPLY, d.seq, d.time, values=self._outputs())
        if self.model is None:
            raise RuntimeError("the device has not been initialized (send INIT first)")
        if d.kind == protocol.OUTPUTS:
            self._set_inputs(d.values)
            self.model.update_outputs(d.time)
            return protocol.Datagram(protocol.REPLY, d.seq, d.time, values=self._outputs())
        if d.kind == protocol.STEP:
            if not 0 < d.value <= self.limits.max_step:
                raise ValueError(
                    f"step size {d.value!r} s: give one above 0 and at most {self.limits.max_step:g} s "
                    "(the device's --max-step)"
                )
            if abs(d.time - self.time) > 1e-9 * max(1.0, abs(self.time)):
                raise ValueError(
                    f"a STEP from t={d.time!r} s, and the device is at t={self.time!r} s: each step "
                    "starts where the last one ended"
                )
            self._set_inputs(d.values)
            self.model.step(d.time, d.value)
            self.time = d.time + d.value
            return protocol.Datagram(protocol.REPLY, d.seq, self.time, values=self._outputs())
        if d.kind == protocol.SAVE:
            if len(self.saved) >= self.limits.max_saves:
                raise RuntimeError(
                    f"{len(self.saved)} states are saved already, the most a client may keep (the device's --max-saves)"
                )
            token = max(self.saved, default=0) + 1
            self.saved[token] = (self.model.get_state(), self.time)
            return protocol.Datagram(protocol.REPLY, d.seq, values=(float(token),))
        if d.kind == protocol.RESTORE:
            token = int(d.value)
            if token not in self.saved:
                raise ValueError(f"no saved state {token}")
            state, self.time = self.saved[token]
            self.model.set_state(state)
            return protocol.Datagram(protocol.REPLY, d.seq, values=self._outputs())
        raise ValueError(f"unknown datagram kind {d.kind}")


def serve(
    model: str,
    port: int,
    address: str = "127.0.0.1",
    requests: int | None = None,
    key: bytes | None = None,
    limits: Limits = Limits(),
    on_bound: Callable[[int], None] | None = None,
) -> None:
    """Answer requests until interrupted (or `requests` of them). Port 0 binds a free port;
    `on_bound` is called with the bound port before the first request is read."""
    device = Device(model, limits)  # checks the model name before anything is bound
    devices: dict[Any, Device] = {}
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((address, port))
    port = sock.getsockname()[1]
    if on_bound is not None:
        on_bound(port)
    sock.settimeout(min(5.0, limits.idle_timeout))
    _announce(device, address, port, key)
    served = 0
    try:
        while requests is None or served < requests:
            data: bytes | None = None
            try:
                data, peer = sock.recvfrom(65536)
            except TimeoutError:
                pass
            now = clock.monotonic()
            for gone in [p for p, d in devices.items() if now - d.seen > limits.idle_timeout]:
                del devices[gone]
            if data is None:
                continue
            reply = _answer(sock, data, peer, key, devices, model, limits, device if not (devices or served) else None)
            if reply is None:
                continue
            sock.sendto(reply.encode(key), peer)
            served += 1
    finally:
        sock.close()


def _announce(device: Device, address: str, port: int, key: bytes | None) -> None:
    """What is served where, on stdout; a warning on stderr when the network can drive it unauthenticated."""
    print(
        f"serving {device.cls.__name__} on udp://{address}:{port}: inputs "
        f"{', '.join(f'u_{i + 1}={v.name}' for i, v in enumerate(device.inputs))}; outputs "
        f"{', '.join(f'y_{i + 1}={v.name}' for i, v in enumerate(device.outputs))}"
        f"{'; datagrams authenticated' if key else ''}",
        flush=True,
    )
    if key is None and not ipaddress.ip_address(address).is_loopback:
        print(
            f"warning: udp://{address}:{port} is reachable from the network and no key is set: anyone who can "
            f"send to it can drive the device (set ${DEVICE_KEY_VARIABLE} or --key-file)",
            file=sys.stderr,
        )


def _answer(
    sock: socket.socket,
    data: bytes,
    peer: Any,
    key: bytes | None,
    devices: dict[Any, Device],
    model: str,
    limits: Limits,
    first: Device | None,
) -> protocol.Datagram | None:
    """The reply to one datagram from `peer` (its session's device made at INIT; `first`, the one
    made before binding, serves the first client), or None after a refused datagram was answered."""
    try:
        request = protocol.decode(data, key)
    except protocol.Refused as e:
        print(f"refused a datagram from {peer}: {e}", file=sys.stderr)
        header = protocol.session_and_seq(data)
        if header is not None:  # answer the sender why, in its session
            session, seq = header
            sock.sendto(protocol.Datagram(protocol.ERROR, seq, text=f"refused: {e}", session=session).encode(key), peer)
        return None
    try:
        if peer not in devices:
            if len(devices) >= limits.max_clients:
                raise RuntimeError(f"{len(devices)} clients are being served, the most the device takes")
            if request.kind != protocol.INIT:
                raise RuntimeError("no such session: send INIT first")
            devices[peer] = first if first is not None else Device(model, limits)
        return devices[peer].handle(request)
    except Exception as e:
        return protocol.Datagram(protocol.ERROR, request.seq, text=f"{type(e).__name__}: {e}", session=request.session)


def free_port(address: str = "127.0.0.1") -> int:
    """A UDP port nothing is bound to right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((address, 0))
        return s.getsockname()[1]


def spawn(
    model: str, port: int, address: str = "127.0.0.1", *options: str, env: dict[str, str] | None = None
) -> subprocess.Popen:
    """`flexfmu device MODEL --port PORT [OPTIONS]` as a child process, returned once its socket is bound."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "flexfmu", "device", model, "--port", str(port), "--address", address, *options],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    assert proc.stdout is not None and proc.stderr is not None  # both piped
    line = proc.stdout.readline()  # printed once the socket is bound
    if not line.startswith("serving"):
        stop(proc)
        raise RuntimeError(
            f"`flexfmu device {model} --port {port}` did not start (is the port taken?): {line}{proc.stderr.read()}"
        )
    return proc


def stop(proc: subprocess.Popen) -> None:
    """End a spawned device (terminate, then kill if it does not go within 5 s)."""
    proc.terminate()
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
