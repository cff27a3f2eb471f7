"""`flexfmu device MODEL --protocol dcp` as the tests start it: a process of its own on a free port of
127.0.0.1, its slave description written into a test's folder, its log (stderr) into a file there
(a pipe nobody reads while it runs would fill and block it)."""

from __future__ import annotations

import atexit
import subprocess
import sys
from pathlib import Path

from flexfmu.gateway.device import free_port

_STARTED: list[subprocess.Popen] = []


@atexit.register
def _end_all() -> None:
    """A test that failed before ending its slave leaves no process behind the session."""
    for proc in _STARTED:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


class Slave:
    def __init__(self, folder: Path, model: str = "sensor", *options: str, port: int | None = None):
        self.port = free_port() if port is None else port
        name = Path(model).stem if model.endswith(".fmu") else model
        self.dcpx = folder / f"{name}_{self.port}.dcpx"
        self.log_file = folder / f"{name}_{self.port}.log"
        with self.log_file.open("w") as log:
            self.proc = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "flexfmu",
                    "device",
                    model,
                    "--protocol",
                    "dcp",
                    "--port",
                    str(self.port),
                    "--dcpx",
                    str(self.dcpx),
                    *options,
                ],
                stdout=subprocess.PIPE,
                stderr=log,
                text=True,
            )
        _STARTED.append(self.proc)
        assert self.proc.stdout is not None
        self.announced = self.proc.stdout.readline()
        if not self.announced.startswith("serving"):
            self.proc.kill()
            self.proc.wait()
            raise AssertionError(self.announced + self.log_file.read_text())

    def end(self) -> str:
        """Stop it (terminate, then kill); its log."""
        if self.proc.poll() is None:
            self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        assert self.proc.stdout is not None
        self.proc.stdout.close()
        return self.log_file.read_text()
