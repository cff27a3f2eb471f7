"""flexfmu as a user installs it: `pip install .` into a fresh virtual environment outside the
repository, then, from an empty directory, `flexfmu build`, `flexfmu run` of a system that ships
with the package, and `flexfmu report paper-b`. The FMU definitions and systems ship inside the
package (flexfmu/shipped/, flexfmu/project.py) and build beside it."""

from __future__ import annotations

import json
import os
import subprocess
import venv
from pathlib import Path

import pytest

PROJECT = Path(__file__).resolve().parent.parent


def _run(args: list[str], cwd: Path, timeout: float = 900) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    done = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, f"{' '.join(map(str, args))}:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """The bin/ folder of a fresh virtual environment with flexfmu installed from this checkout."""
    root = tmp_path_factory.mktemp("installed")
    venv.create(root / "venv", with_pip=True)
    python = root / "venv" / "bin" / "python"
    _run([str(python), "-m", "pip", "install", "--quiet", "--no-compile", str(PROJECT)], root)
    return python.parent


@pytest.mark.integration
def test_installed_flexfmu_builds_runs_a_shipped_system_and_writes_a_report(installed, tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    flexfmu = str(installed / "flexfmu")
    site = _run([str(installed / "python"), "-c", "import flexfmu, sys; print(flexfmu.__file__)"], empty).stdout
    assert not site.strip().startswith(str(PROJECT))  # the installed copy, not this checkout
    built = _run([flexfmu, "build"], empty, timeout=1200).stdout
    assert built.count(": wrote ") == 15 and "/shipped/build/fmus/" in built
    ran = _run([flexfmu, "run", "systems/paper_b/experiment1.ssd", "--output", "e1.csv", "--plot", "e1.png"], empty)
    assert "the system that ships with flexfmu" in ran.stderr and "algebraic.converged: first true at" in ran.stdout
    assert (empty / "e1.csv").read_text().startswith("time,") and (empty / "e1.png").read_bytes()[:4] == b"\x89PNG"
    arguments = ["--seeds", "1", "--levels", "default", "--horizon", "2.5", "--cutoff-seeds", "1", "--workers", "2"]
    _run([flexfmu, "report", "paper-b", "--out", "x", *arguments], empty, timeout=1800)
    text = (empty / "x" / "report.md").read_text()
    assert "## Table 2: algebraic identifier, noise default" in text and "## Targets" in text
    data = json.loads((empty / "x" / "paper_b.json").read_text())
    assert len(data["targets"]) == 9 and not data["errors"]
    assert sorted(p.name for p in empty.iterdir()) == ["e1.csv", "e1.png", "x"]  # nothing else written here
