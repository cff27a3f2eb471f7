"""`flexfmu device MODEL --protocol dcp`: a DCP 1.0 slave on UDP_IPv4 (the transport of DCP over
UDP: one PDU per datagram). The control socket is the description's `Control` address; the input
data (DAT_input_output) of each data id comes to the port its CFG_source_network_information
names, the control port or one of the description's available ports, which the server opens at
STC_prepare. Outputs go from the control socket to the CFG_target_network_information address.

DCP has no authentication: the server listens on loopback unless told otherwise, and says so
when it listens beyond it (flexfmu's FXG2 protocol with its key is the choice for an untrusted
network).
"""

from __future__ import annotations

import dataclasses
import ipaddress
import selectors
import socket
import sys
import time as clock
import uuid as uuidlib
from collections.abc import Callable
from fractions import Fraction
from pathlib import Path

from . import description
from .constants import OpMode, PduType, State
from .description import LogTemplate, SlaveDescription
from .logs import LOG_CATEGORY, LOG_ERROR, LOG_INFO
from .slave import Engine
from .unit import Unit, open_unit

# a fixed namespace: a model's slave has the same uuid on every machine and every run
_NAMESPACE = uuidlib.UUID("6c0b3f5e-6a52-4d0e-9a57-3c4f8e1d2b70")


def describe(
    unit: Unit,
    host: str,
    port: int,
    resolution: Fraction | None = None,
    heartbeat: float | None = 2.0,
    uuid: str | None = None,
) -> SlaveDescription:
    """The slave description of `unit` served at host:port, in the time resolution of its step
    (its fixed step, else 1 ms), in NRT and SRT, with a heartbeat the slave monitors."""
    if resolution is None:
        step = unit.step_size or 0.001
        resolution = Fraction(step).limit_denominator(10**9)
    return SlaveDescription(
        name=unit.name,
        uuid=str(uuidlib.UUID(uuid)) if uuid else str(uuidlib.uuid5(_NAMESPACE, unit.name)),
        variables=tuple(dataclasses.replace(v, variability=v.variability_written) for v in unit.variables),
        op_modes=frozenset({OpMode.NRT, OpMode.SRT}),
        resolution=resolution,
        resolution_fixed=True,
        host=host,
        port=port,
        data_ports=(1024, 65535),
        heartbeat=Fraction(heartbeat).limit_denominator(1000) if heartbeat else None,
        capabilities={
            "canAcceptConfigPdus": True,
            "canHandleReset": True,
            "canHandleVariableSteps": True,
            "canMonitorHeartbeat": heartbeat is not None,
            "canProvideLogOnRequest": True,
            "canProvideLogOnNotification": True,
        },
        nrt_steps=(1, 2**32 - 1),
        log_categories={LOG_CATEGORY: "flexfmu"},
        log_templates={
            LOG_ERROR: LogTemplate(LOG_CATEGORY, 1, "%string"),
            LOG_INFO: LogTemplate(LOG_CATEGORY, 3, "%string"),
        },
    )


class Server:
    """The slave on its sockets; `serve` answers until `stop` or a signal.

    Each master (by its address) drives a slave of its own, an `Engine` over a unit of its own, as
    if the address held one slave per master: a master that vanished without deregistering (a
    killed process) does not keep the next one out until its heartbeat runs out. At most
    `max_masters` are served at once; a slave back in ALIVE is dropped."""

    def __init__(
        self,
        desc: SlaveDescription,
        make_unit: Callable[[], Unit],
        log: Callable[[str], None] | None = None,
        max_masters: int = 16,
    ):
        self.desc, self._make_unit, self.max_masters = desc, make_unit, max_masters
        self._log = log or (lambda text: print(text, file=sys.stderr, flush=True))
        self.engines: dict[tuple[str, int], Engine] = {}
        self.control = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.control.bind((desc.host, desc.port))
        self.port = self.control.getsockname()[1]
        self._data: dict[int, socket.socket] = {}
        self._selector = selectors.DefaultSelector()
        self._selector.register(self.control, selectors.EVENT_READ)
        self._running = True

    def _engine(self, peer: tuple[str, int]) -> Engine | None:
        engine = self.engines.get(peer)
        if engine is None:
            if len(self.engines) >= self.max_masters:
                self._log(f"refused {peer[0]}:{peer[1]}: {len(self.engines)} masters are served, the most taken")
                return None
            name = f"[master {peer[0]}:{peer[1]}] "
            engine = Engine(self.desc, self._make_unit, lambda text: self._log(name + text))
            self.engines[peer] = engine
        return engine

    def _route(self, data: bytes, peer: tuple[str, int], port: int) -> Engine | None:
        """The slave a datagram is for: its master's; a DAT_input_output from elsewhere (another
        slave's outputs, or this one's sent back to itself) goes to the one slave that takes its
        data id on the port it came to."""
        if data[:1] == bytes([PduType.DAT_input_output]) and len(data) >= 5 and peer not in self.engines:
            data_id = int.from_bytes(data[3:5], "little")
            takers = [
                e for e in self.engines.values() if data_id in e.config.inputs and e.config.source.get(data_id) == port
            ]
            return takers[0] if len(takers) == 1 else None
        return self._engine(peer)

    def _drop_idle(self) -> None:
        for peer in [p for p, e in self.engines.items() if e.state == State.ALIVE and e.master is None]:
            self.engines.pop(peer).close()

    def _sync_data_sockets(self) -> None:
        wanted = {
            p
            for e in self.engines.values()
            if e.state not in (State.ALIVE, State.CONFIGURATION)
            for p in e.config.source.values()
            if p != self.port
        }
        for port in set(self._data) - wanted:
            sock = self._data.pop(port)
            self._selector.unregister(sock)
            sock.close()
        for port in wanted - set(self._data):
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                sock.bind((self.desc.host, port))
            except OSError as e:
                sock.close()
                self._log(f"cannot receive inputs on {self.desc.host}:{port}: {e.strerror}")
                continue
            self._data[port] = sock
            self._selector.register(sock, selectors.EVENT_READ)

    def serve(self, until: Callable[[], bool] = lambda: False) -> None:
        try:
            while self._running and not until():
                deadlines = [d for d in (e.deadline() for e in self.engines.values()) if d is not None]
                wait = 0.5 if not deadlines else max(0.0, min(0.5, min(deadlines) - clock.monotonic()))
                for key, _ in self._selector.select(wait):
                    sock = key.fileobj
                    assert isinstance(sock, socket.socket)
                    try:
                        data, peer = sock.recvfrom(65536)
                    except OSError:
                        continue
                    engine = self._route(data, peer, sock.getsockname()[1])
                    if engine is not None:
                        self._send(engine.receive(data, peer))
                    self._sync_data_sockets()
                for engine in list(self.engines.values()):
                    self._send(engine.tick())
                self._drop_idle()
        finally:
            self.close()

    def _send(self, out: list[tuple[bytes, tuple[str, int]]]) -> None:
        for data, to in out:
            try:
                self.control.sendto(data, to)
            except OSError as e:
                self._log(f"cannot send to {to[0]}:{to[1]}: {e.strerror}")

    def stop(self) -> None:
        self._running = False

    def close(self) -> None:
        for engine in self.engines.values():
            engine.close()
        self.engines.clear()
        for sock in [self.control, *self._data.values()]:
            try:
                self._selector.unregister(sock)
            except (KeyError, ValueError):
                pass
            sock.close()
        self._data.clear()


def serve(
    what: str,
    port: int,
    address: str = "127.0.0.1",
    dcpx: Path | None = None,
    heartbeat: float | None = 2.0,
    on_ready: Callable[[Server, Path], None] | None = None,
    resolution: Fraction | None = None,
    uuid: str | None = None,
) -> None:
    """Serve a model (by name) or an FMU (by path) as a DCP slave on address:port until interrupted;
    its slave description is written to `dcpx` (default: <name>.dcpx in the current folder)."""
    probe = open_unit(what)  # checks the name or the FMU before anything is bound
    try:
        desc = describe(probe, address, port, resolution, heartbeat, uuid)
        server = Server(desc, lambda: open_unit(what))
        if port == 0:  # the port bound, in the description the master reads
            desc = server.desc = describe(probe, address, server.port, desc.resolution, heartbeat, uuid)
    finally:
        probe.close()
    path = Path(dcpx) if dcpx else Path.cwd() / f"{desc.name}.dcpx"
    description.write(desc, path)
    inputs = ", ".join(f"{v.name} (vr {v.value_reference})" for v in desc.variables if v.causality == "input")
    outputs = ", ".join(f"{v.name} (vr {v.value_reference})" for v in desc.variables if v.causality == "output")
    print(
        f"serving {desc.name} as a DCP slave on udp://{address}:{server.port} (NRT and SRT, "
        f"time resolution {desc.resolution} s); inputs {inputs or 'none'}; outputs {outputs or 'none'}; "
        f"slave description {path}",
        flush=True,
    )
    if not ipaddress.ip_address(address).is_loopback:
        print(
            f"warning: udp://{address}:{server.port} is reachable from the network, and DCP has no "
            "authentication: anyone who can send to it can drive this slave (use --protocol fxg2 with a key "
            "on an untrusted network)",
            file=sys.stderr,
            flush=True,
        )
    if on_ready is not None:
        on_ready(server, path)
    server.serve()
