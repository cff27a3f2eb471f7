"""Every system configuration in systems/ validates (its SSP connectors declared, as other SSP tools
need them), exports as an .ssp that fmpy's SSP reader accepts, and runs a short horizon."""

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
    assert not [w for w in desc.warnings if "ssd:Connectors" in w]  # every component declares its connectors
    horizon = min(desc.stop_time, desc.start_time + 0.5)
    csv = tmp_path / "out.csv"
    result = run_system(path, stop_time=horizon, csv=csv)
    assert result.time[-1] == pytest.approx(horizon)
    assert result.signals and all(np.all(np.isfinite(v)) for v in result.signals.values())
    assert len(csv.read_text().splitlines()) == len(result.time) + 1


@pytest.mark.parametrize("path", SYSTEMS, ids=lambda p: str(p.relative_to(p.parents[1])))
def test_system_exports_as_a_standard_ssp(tmp_path, project_fmus, path):
    from fmpy.ssp.ssd import read_ssd

    from flexfmu.ssp.export import export_ssp

    archive = export_ssp(path, tmp_path / f"{path.stem}.ssp")
    system = read_ssd(str(archive)).system
    assert {e.name for e in system.elements} == set(load_system(path).components)
    for element in system.elements:  # fmpy reads the declared connectors
        assert element.connectors, element.name
