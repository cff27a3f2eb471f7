"""Shared fixtures: the project's FMUs (built once, incrementally), test-only FMUs, the C importer."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import pytest
from hypothesis import HealthCheck, settings

from flexfmu.gateway import device
from flexfmu.packaging import builder

# tests/test_fuzz.py's profiles: FLEXFMU_FUZZ=nightly for 2,000 examples a reader (benchmarks/fuzz.py)
_FUZZ = {"deadline": None, "suppress_health_check": [HealthCheck.too_slow, HealthCheck.function_scoped_fixture]}
settings.register_profile("ci", max_examples=30, **_FUZZ)
settings.register_profile("nightly", max_examples=2000, **_FUZZ)
settings.load_profile(os.environ.get("FLEXFMU_FUZZ", "ci"))

TESTS = Path(__file__).parent
PROJECT = TESTS.parent
ORDINARY_PATH = "/usr/bin:/bin"
# The variables that choose OpenBLAS's kernel (set on some machines, whose processors older builds
# mishandle). Another kernel sums in another order, so a process started without them computes
# other last digits: a C host whose answer is compared bit for bit with this process's gets them.
# The project's own builds treat a compiler warning of the runtime as an error (a user's never do).
os.environ.setdefault("FLEXFMU_WERROR", "1")
BLAS_KERNEL = {k: os.environ[k] for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE") if k in os.environ}
ORDINARY_ENV = {"PATH": ORDINARY_PATH, **BLAS_KERNEL}
VERSION = f"python{sys.version_info.major}.{sys.version_info.minor}"


@pytest.fixture(scope="session")
def project_fmus(sensor_device) -> dict[str, Path]:
    """Every FMU defined in fmus/, built into build/fmus (where systems/ expect them); the
    UdpGateway among them runs against the session's `flexfmu device sensor`."""
    return {p.stem: p for p in builder.build_fmus()}


class Installed:
    """flexfmu installed with `pip install` into a fresh virtual environment (with pytest, which the
    walkthrough runs), and the environment a user's shell gives it: that environment's bin/ first on
    PATH, and a cache folder of its own (XDG_CACHE_HOME), where the installed package builds."""

    def __init__(self, root: Path) -> None:
        import venv

        self.bin = root / "venv" / "bin"
        self.cache = root / "cache"
        drop = ("PYTHONPATH", "VIRTUAL_ENV", "XDG_CACHE_HOME")
        self.env = {k: v for k, v in os.environ.items() if k not in drop}
        self.env.update(PATH=f"{self.bin}{os.pathsep}{os.environ.get('PATH', '')}", XDG_CACHE_HOME=str(self.cache))
        venv.create(root / "venv", with_pip=True)
        self.run(
            [str(self.bin / "python"), "-m", "pip", "install", "--quiet", "--no-compile", str(PROJECT), "pytest"], root
        )

    def run(self, args: list[str], cwd: Path, timeout: float = 900, **kwargs) -> subprocess.CompletedProcess[str]:
        """`args` in `cwd`; a failure shows its output's tails."""
        done = subprocess.run(args, cwd=cwd, env=self.env, capture_output=True, text=True, timeout=timeout, **kwargs)
        assert done.returncode == 0, f"{' '.join(map(str, args))}:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
        return done


@pytest.fixture(scope="session")
def installed(tmp_path_factory) -> Installed:
    return Installed(tmp_path_factory.mktemp("installed"))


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
    subprocess.run(
        [
            "gcc",
            "-O1",
            "-Wall",
            "-Werror",
            f"-I{headers}",
            "-o",
            str(exe),
            str(TESTS / "c" / "importer.c"),
            "-ldl",
            "-lpthread",
        ],
        check=True,
    )
    return exe


@pytest.fixture(scope="session")
def fmi3_fmus(sensor_device, tmp_path_factory) -> dict[str, Path]:
    """Every FMU of fmus/ as FMI 3.0 (the UdpGateway against the session's `flexfmu device sensor`)."""
    return {p.stem: p for p in builder.build_fmus(out_dir=tmp_path_factory.mktemp("fmi3"), fmi=3)}


@pytest.fixture(scope="session")
def c_importer3(tmp_path_factory) -> Path:
    """A plain C FMI 3.0 importer that links nothing of Python."""
    exe = tmp_path_factory.mktemp("c_importer3") / "importer3"
    headers = Path(fmpy.__file__).parent / "c-code"
    source = TESTS / "c" / "importer3.c"
    subprocess.run(
        ["gcc", "-O1", "-Wall", "-Werror", f"-I{headers}", "-o", str(exe), str(source), "-ldl", "-lpthread"], check=True
    )
    return exe


FEEDTHROUGH_TOKEN = "{6c1d3b0e-4b52-4a0c-9b9e-2f6a1f0c3e71}"
FEEDTHROUGH_DESCRIPTION = f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Fmi3Feedthrough" instantiationToken="{FEEDTHROUGH_TOKEN}"
    description="y = u, and a stair counting time events" generationTool="flexfmu tests/c/fmi3_feedthrough.c">
  <CoSimulation modelIdentifier="Fmi3Feedthrough" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.002"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="u" valueReference="1" causality="input" start="0" description="the input"/>
    <Float64 name="y" valueReference="2" causality="output" description="the input, unchanged"/>
    <Float64 name="period" valueReference="3" causality="parameter" variability="fixed" start="0.1"/>
    <Int32 name="steps" valueReference="4" causality="output" variability="discrete" description="time events so far"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies="1" dependenciesKind="dependent"/>
    <Output valueReference="4" dependencies=""/>
    <InitialUnknown valueReference="2" dependencies="1" dependenciesKind="dependent"/>
    <InitialUnknown valueReference="4" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
"""


@pytest.fixture(scope="session")
def feedthrough3(tmp_path_factory) -> Path:
    """tests/c/fmi3_feedthrough.c as an FMI 3.0 FMU: another tool's FMU, of nothing of ours."""
    root = tmp_path_factory.mktemp("feedthrough3")
    binary = root / "Fmi3Feedthrough.so"
    headers = Path(fmpy.__file__).parent / "c-code"
    source = TESTS / "c" / "fmi3_feedthrough.c"
    subprocess.run(
        ["gcc", "-shared", "-fPIC", "-O1", "-Wall", "-Werror", f"-I{headers}", "-o", str(binary), str(source)],
        check=True,
    )
    fmu = root / "Fmi3Feedthrough.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", FEEDTHROUGH_DESCRIPTION)
        z.write(binary, "binaries/x86_64-linux/Fmi3Feedthrough.so")
    return fmu


@pytest.fixture(scope="session")
def decoy_python(tmp_path_factory) -> Path:
    """A directory laid out like another installation of this Python version: bin/python3 and
    bin/VERSION, and a lib/VERSION/os.py that raises, so that an interpreter that takes its
    standard library from here fails at once and says so."""
    root = tmp_path_factory.mktemp("decoy_python")
    (root / "bin").mkdir()
    for name in ("python3", VERSION):
        exe = root / "bin" / name
        exe.write_text("#!/bin/sh\necho decoy python >&2\nexit 99\n")
        exe.chmod(0o755)
    lib = root / "lib" / VERSION
    (lib / "lib-dynload").mkdir(parents=True)
    for module in ("os.py", "encodings/__init__.py", "site.py"):
        (lib / module).parent.mkdir(parents=True, exist_ok=True)
        (lib / module).write_text("raise ImportError('the decoy standard library was imported')\n")
    return root


@pytest.fixture(scope="session")
def host_environments(decoy_python) -> dict[str, tuple[dict[str, str], Path | None]]:
    """name -> (environment, working directory) in which a C host is started: 'bare' (empty),
    'ordinary' (a PATH on which /usr/bin/python3 is another Python) and 'hostile' (the decoy first
    on PATH and as the current directory, PYTHONHOME and PYTHONPATH pointing into it). Each keeps
    this process's BLAS_KERNEL, so that the host computes what this process computes."""
    decoy = decoy_python
    return {
        "bare": (dict(BLAS_KERNEL), None),
        "ordinary": ({**ORDINARY_ENV, "HOME": str(Path.home()), "LANG": "C.UTF-8"}, None),
        "hostile": (
            {
                "PATH": f"{decoy / 'bin'}:{ORDINARY_PATH}",
                "PYTHONHOME": str(decoy),
                "PYTHONPATH": str(decoy / "lib" / VERSION),
                "PYTHONNOUSERSITE": "",
                "LANG": "C.UTF-8",
                **BLAS_KERNEL,
            },
            decoy,
        ),
    }


# An integration test builds or runs real FMUs: it uses one of these fixtures, or is marked
# `@pytest.mark.integration` (its module's `pytestmark`). The others test models and algorithms alone:
# `pytest -m "not integration"` is that inner loop, and a test left unmarked that builds or opens an
# FMU fails there, saying to mark it (`_no_fmus_unless_integration`).
REAL_FMUS = {
    "project_fmus",
    "portable_fmus",
    "test_fmus",
    "c_importer",
    "host_environments",
    "fmi3_fmus",
    "c_importer3",
    "feedthrough3",
    "portable_fmi3_fmus",
    "installed",
}


def pytest_collection_modifyitems(config, items):
    for item in items:
        if REAL_FMUS & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.integration)


@pytest.fixture(autouse=True)
def _no_fmus_unless_integration(request, monkeypatch):
    """An unmarked test may not build an FMU nor open one: it would be slow, and need gcc."""
    if request.node.get_closest_marker("integration") is not None:
        return

    def refused(*args, **kwargs):
        raise AssertionError(f"{request.node.nodeid} builds or opens an FMU: mark it @pytest.mark.integration")

    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    from flexfmu.packaging import builder

    for owner, name in (
        (builder, "ensure_built"),
        (builder, "build_fmus"),
        (FMU2Slave, "__init__"),
        (FMU3Slave, "__init__"),
    ):
        monkeypatch.setattr(owner, name, refused)


DEVICE_PORT = 50600  # the UdpGateway FMU's default device_port, so generic tests run it with defaults


@pytest.fixture(scope="session")
def sensor_device():
    """`flexfmu device sensor` on 127.0.0.1:50600 for the whole session, and `flexfmu device sensor
    --protocol dcp` on 50700 writing fmu_driver.DCP_SLAVE_DESCRIPTION: every generic test of the FMUs
    in fmus/ then runs the UdpGateway and the DcpGateway against them. Always stopped at the end."""
    from dcp_slaves import Slave
    from fmu_driver import DCP_SLAVE_DESCRIPTION, DCP_SLAVE_PORT

    proc = device.spawn("sensor", DEVICE_PORT)
    DCP_SLAVE_DESCRIPTION.parent.mkdir(exist_ok=True)
    try:
        dcp = Slave(DCP_SLAVE_DESCRIPTION.parent, "sensor", port=DCP_SLAVE_PORT)
    except BaseException:
        device.stop(proc)
        raise
    assert dcp.dcpx == DCP_SLAVE_DESCRIPTION
    try:
        yield proc
    finally:
        dcp.end()
        device.stop(proc)
