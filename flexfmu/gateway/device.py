"""`flexfmu device MODEL --port P`: serve one of flexfmu's models over UDP the way a rig would
answer a UdpGateway (protocol.py). The model's inputs take u_1.., its Real outputs give y_1.., in
declaration order. Each client (address and port) gets its own model instance; INIT restarts it."""
from __future__ import annotations

import socket
import subprocess
import sys
from typing import Any

from .. import models
from ..model import Model
from . import protocol


def _model_class(name: str) -> type[Model]:
    for cls_name in models.__all__:
        if cls_name.lower() == name.lower().replace("_", ""):
            return getattr(models, cls_name)
    raise ValueError(f"no model {name!r}; give one of: {', '.join(models.__all__)}")


class Device:
    def __init__(self, model: str):
        self.cls = _model_class(model)
        self.inputs, self.outputs = self._declared("input"), self._declared("output")
        self.model: Model | None = None
        self.saved: dict[int, dict[str, Any]] = {}
        self.time = 0.0

    def _declared(self, causality: str) -> list:
        return [v for v in self.cls.variables if v.causality == causality and
                (causality == "input" or v.type_name == "Real")]

    def _signals(self, names: str, causality: str) -> list:
        known = {v.name: v for v in self._declared(causality)}
        chosen = [x.strip() for x in names.split(",") if x.strip()]
        for name in chosen:
            if name not in known:
                raise ValueError(f"{self.cls.__name__} has no {causality} {name!r}; its {causality}s: {', '.join(known)}")
        return [known[n] for n in chosen]

    def _set_inputs(self, values: tuple[float, ...]) -> None:
        for v, x in zip(self.inputs, values):
            setattr(self.model, v.name, v.start.__class__(x))

    def _outputs(self) -> tuple[float, ...]:
        return tuple(float(getattr(self.model, v.name)) for v in self.outputs)

    def handle(self, d: protocol.Datagram) -> protocol.Datagram:
        if d.kind == protocol.INIT:
            parameters, inputs, outputs = (d.text.split("\n") + ["", ""])[:3]
            self.inputs = self._signals(inputs, "input") if inputs.strip() else self._declared("input")
            self.outputs = self._signals(outputs, "output") if outputs.strip() else self._declared("output")
            self.model = self.cls()
            for item in filter(None, (x.strip() for x in parameters.split(";"))):
                name, _, value = item.partition("=")
                v = self.cls.variable(name.strip())
                setattr(self.model, v.name, v.start.__class__(value) if not isinstance(v.start, bool)
                        else value.strip().lower() in ("1", "true"))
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
            self._set_inputs(d.values)
            self.model.step(d.time, d.value)
            self.time = d.time + d.value
            return protocol.Datagram(protocol.REPLY, d.seq, self.time, values=self._outputs())
        if d.kind == protocol.SAVE:
            token = len(self.saved) + 1
            self.saved[token] = self.model.get_state()
            return protocol.Datagram(protocol.REPLY, d.seq, values=(float(token),))
        if d.kind == protocol.RESTORE:
            self.model.set_state(self.saved[int(d.value)])
            return protocol.Datagram(protocol.REPLY, d.seq, values=self._outputs())
        raise ValueError(f"unknown datagram kind {d.kind}")


def serve(model: str, port: int, address: str = "127.0.0.1", requests: int | None = None) -> None:
    """Answer requests until interrupted (or `requests` of them)."""
    device = Device(model)  # checks the model name before anything is bound
    devices: dict[Any, Device] = {}
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((address, port))
    print(f"serving {device.cls.__name__} on udp://{address}:{port}: inputs "
          f"{', '.join(f'u_{i + 1}={v.name}' for i, v in enumerate(device.inputs))}; outputs "
          f"{', '.join(f'y_{i + 1}={v.name}' for i, v in enumerate(device.outputs))}", flush=True)
    served = 0
    try:
        while requests is None or served < requests:
            data, peer = sock.recvfrom(65536)
            try:
                request = protocol.decode(data)
            except ValueError as e:
                print(f"dropped a datagram from {peer}: {e}", file=sys.stderr)
                continue
            try:
                if peer not in devices:
                    devices[peer] = Device(model) if devices else device
                reply = devices[peer].handle(request)
            except Exception as e:
                reply = protocol.Datagram(protocol.ERROR, request.seq, text=f"{type(e).__name__}: {e}")
            sock.sendto(reply.encode(), peer)
            served += 1
    finally:
        sock.close()


def free_port(address: str = "127.0.0.1") -> int:
    """A UDP port nothing is bound to right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((address, 0))
        return s.getsockname()[1]


def spawn(model: str, port: int, address: str = "127.0.0.1") -> subprocess.Popen:
    """`flexfmu device MODEL --port PORT` as a child process, returned once its socket is bound."""
    proc = subprocess.Popen([sys.executable, "-m", "flexfmu.cli", "device", model, "--port", str(port),
                             "--address", address], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()  # printed once the socket is bound
    if not line.startswith("serving"):
        stop(proc)
        raise RuntimeError(f"`flexfmu device {model} --port {port}` did not start (is the port taken?): "
                           f"{line}{proc.stderr.read()}")
    return proc


def stop(proc: subprocess.Popen) -> None:
    """End a spawned device (terminate, then kill if it does not go within 5 s)."""
    proc.terminate()
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
