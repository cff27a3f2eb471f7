"""flexfmu as a user installs it: `pip install .` into a fresh virtual environment outside the
repository, then, from an empty directory, `flexfmu build`, `flexfmu run` of a system that ships
with the package, and `flexfmu report paper-b`. The FMU definitions and systems ship inside the
package (flexfmu/shipped/, flexfmu/project.py) and build beside it."""

from __future__ import annotations

import json
import math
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
    assert sorted(p.name for p in empty.iterdir()) == ["e1.csv", "e1.png", "x"]  # nothing else written here
    _paper_b_report_is_whole(empty / "x")


def _paper_b_report_is_whole(out: Path) -> None:
    """report paper-b's tables, figures and JSON (one seed at default noise, 2.5 s runs; the report's
    one run in the tests, here, as an installed flexfmu writes it)."""
    from flexfmu.reports import paper_b

    text = (out / "report.md").read_text()
    assert "## Table 2: algebraic identifier, noise default" in text
    assert "| 1.690 kg, paper | 0.33 s | 0.61 s | 1.27 s |" in text  # the paper's numbers beside ours
    assert "## Table 3" in text and "## Targets" in text
    assert "## Agreement with the paper" in text and "not reproduced" in text
    for fig in ("fig3_signals", "fig7_cutoff", "fig8_experiment1", "fig9_experiment2", "fig10_experiment3"):
        assert (out / f"{fig}.png").read_bytes()[:4] == b"\x89PNG"
    data = json.loads((out / "paper_b.json").read_text())
    assert len(data["targets"]) == 9 and not data["errors"]
    # per type: quadrature, 1024, span 1, five more spans; no quantization (types 1, 2); at rest; the paper's
    # convergence test; the 50 ms hit; cut-offs
    assert len(data["runs"]) == 3 * (3 + 3 + 3 + 5 * 3) + 2 * 3 + 3 + 3 + 3 + 6
    assert "## The cells not reproduced, and the measured variants that reproduce them" in text
    assert "| 1.150 kg | paper's, Δ 0.015, M 150 |" in text  # Table 3 with both tests
    for row in data["unreproduced"]["least_squares"]:
        ours = math.inf if row["ours"] == "inf" else row["ours"]
        assert "not reproduced" in paper_b.within_factor_2(ours, row["paper"])
