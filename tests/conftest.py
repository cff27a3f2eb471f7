"""Shared fixtures: the project's FMUs (built once, incrementally), test-only FMUs, the C importer."""
from __future__ import annotations

import subprocess
from pathlib import Path

import fmpy
import pytest

from flexfmu.build import builder
from flexfmu.gateway import device

TESTS = Path(__file__).parent
PROJECT = TESTS.parent


@pytest.fixture(scope="session")
def project_fmus() -> dict[str, Path]:
    """Every FMU defined in fmus/, built into build/fmus (where systems/ expect them)."""
    return {p.stem: p for p in builder.build_fmus()}


@pytest.fixture(scope="session")
def test_fmus(tmp_path_factory) -> dict[str, Path]:
    """The test-only FMUs of tests/fmus."""
    out = tmp_path_factory.mktemp("test_fmus")
    return {p.stem: p for p in builder.build_fmus(out_dir=out, fmus_dir=TESTS / "fmus")}


@pytest.fixture(scope="session")
def c_importer(tmp_path_factory) -> Path:
    """A plain C FMI 2.0 importer that links nothing of Python."""
    exe = tmp_path_factory.mktemp("c_importer") / "importer"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["gcc", "-O1", "-Wall", "-Werror", f"-I{headers}", "-o", str(exe),
                    str(TESTS / "c" / "importer.c"), "-ldl"], check=True)
    return exe


DEVICE_PORT = 50600  # the UdpGateway FMU's default device_port, so generic tests run it with defaults


@pytest.fixture(scope="session", autouse=True)
def sensor_device():
    """`flexfmu device sensor` on 127.0.0.1:50600 for the whole session: every generic test of the
    FMUs in fmus/ then runs the UdpGateway against it. Always stopped at the end."""
    proc = device.spawn("sensor", DEVICE_PORT)
    try:
        yield proc
    finally:
        device.stop(proc)
