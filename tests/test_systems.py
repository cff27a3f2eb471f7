"""Every system configuration in systems/ validates and runs a short horizon."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flexfmu import load_system, run_system

SYSTEMS = sorted((Path(__file__).parent.parent / "systems").rglob("*.ssd"))


def test_there_are_systems():
    assert SYSTEMS


@pytest.mark.parametrize("path", SYSTEMS, ids=lambda p: str(p.relative_to(p.parents[1])))
def test_system_validates_and_runs(tmp_path, project_fmus, path):
    desc = load_system(path)
    horizon = min(desc.stop_time, desc.start_time + 0.5)
    csv = tmp_path / "out.csv"
    result = run_system(path, stop_time=horizon, csv=csv)
    assert result.time[-1] == pytest.approx(horizon)
    assert result.signals and all(np.all(np.isfinite(v)) for v in result.signals.values())
    assert len(csv.read_text().splitlines()) == len(result.time) + 1
