"""The contract between the master's algorithm and what it steps (flexfmu/master/simulator.py),
checked the way a type checker sees it: mypy in strict mode over the algorithm, the step loop, the
protocol and the fake, each FMU-backed component and the fake held to the `Simulator` protocol."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

MASTER = Path(__file__).parent.parent / "flexfmu" / "master"
CONTRACT = ("simulator.py", "algorithm.py", "execution.py", "fake.py")


def _strict(tmp_path: Path, *files: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "--follow-imports=silent", "--cache-dir", str(tmp_path / "cache")]
        + [str(f) for f in files],
        capture_output=True,
        text=True,
    )


def test_the_algorithm_and_the_fake_pass_mypy_strict_against_the_protocol(tmp_path):
    done = _strict(tmp_path, *(MASTER / f for f in CONTRACT))
    assert done.returncode == 0, done.stdout + done.stderr


def test_a_fake_that_breaks_the_protocol_fails_the_check(tmp_path):
    """The check can fail: the fake without one member of the protocol is no Simulator."""
    broken = tmp_path / "flexfmu_fake_broken.py"
    text = (MASTER / "fake.py").read_text().replace("def read_call(", "def read_call_renamed(")
    broken.write_text(text.replace("from ..", "from flexfmu.").replace("from .", "from flexfmu.master."))
    done = _strict(tmp_path, broken)
    assert done.returncode != 0 and "read_call" in done.stdout
