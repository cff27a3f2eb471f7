"""flexfmu as a user installs it: `pip install .` into a fresh virtual environment outside the
repository (tests/conftest.py's `installed`), then, from an empty directory, `flexfmu build` and
`flexfmu report paper-b`. The FMU definitions and systems ship inside the package
(flexfmu/shipped/, flexfmu/project.py), and it builds into the user's cache, never into itself.
README's Quickstart and walkthrough run the same way in tests/test_walkthrough.py."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

PROJECT = Path(__file__).resolve().parent.parent


@pytest.mark.integration
def test_installed_flexfmu_builds_into_the_user_cache_and_writes_a_report(installed, tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    flexfmu = str(installed.bin / "flexfmu")
    site = installed.run([str(installed.bin / "python"), "-c", "import flexfmu; print(flexfmu.__file__)"], empty)
    package = Path(site.stdout.strip()).parent
    assert not package.is_relative_to(PROJECT)  # the installed copy, not this checkout
    built = installed.run([flexfmu, "build"], empty, timeout=1200).stdout
    cache = installed.cache / "flexfmu" / "build" / "fmus"
    assert f"16 FMUs in {cache} (" in built, built[-2000:]
    assert len(list(cache.glob("*.fmu"))) == 16 and not (package / "shipped" / "build").exists()
    arguments = ["--seeds", "1", "--levels", "default", "--horizon", "2.5", "--cutoff-seeds", "1", "--workers", "2"]
    installed.run([flexfmu, "report", "paper-b", "--out", "x", *arguments], empty, timeout=1800)
    assert sorted(p.name for p in empty.iterdir()) == ["x"]  # nothing else written here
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
