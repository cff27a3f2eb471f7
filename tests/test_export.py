"""Systems out to other tools (SSP archive) and real-time pacing for hardware in the loop."""
from __future__ import annotations

import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd

from flexfmu import run_system
from flexfmu.cli import main
from flexfmu.master.errors import InputError
from flexfmu.master.export import export_ssp
from flexfmu.master.observers import RealTimePacer
from flexfmu.master.run import execute
from flexfmu.master.ssp import load_system

PAPER_B = Path(__file__).parent.parent / "systems" / "paper_b" / "experiment1.ssd"


def test_ssp_export_reads_in_fmpy_and_runs_like_the_source(tmp_path, project_fmus):
    out = export_ssp(PAPER_B, tmp_path / "e1.ssp")
    with zipfile.ZipFile(out) as z:
        names = set(z.namelist())
    # a component with bound values gets its own copy of its FMU, starting from them (flexfmu/master/start_values.py)
    assert {"SystemStructure.ssd", "resources/GravityArm_arm.fmu", "resources/MotorServo.fmu",
            "resources/encoder.ssv"} <= names
    assert [e.name for e in read_ssd(str(out)).system.elements][:3] == ["trajectory", "motor", "arm"]
    a = run_system(out, stop_time=1.0, seed=3)
    b = run_system(PAPER_B, stop_time=1.0, seed=3)
    assert set(a.signals) == set(b.signals)
    for name in b.signals:
        np.testing.assert_array_equal(a[name], b[name])


def test_export_of_a_bad_system_writes_nothing(tmp_path):
    bad = tmp_path / "bad.ssd"
    bad.write_text(PAPER_B.read_text().replace("GravityArm.fmu", "Nope.fmu"))
    with pytest.raises(InputError, match="Nope.fmu does not exist"):
        export_ssp(bad, tmp_path / "bad.ssp")
    assert not list(tmp_path.glob("bad.ssp*"))


def test_export_command(tmp_path, project_fmus, capsys):
    assert main(["export", str(PAPER_B), "--ssp", str(tmp_path / "x.ssp")]) == 0
    assert (tmp_path / "x.ssp").is_file() and "wrote" in capsys.readouterr().out


@pytest.mark.parametrize("factor", [1.0, 4.0])
def test_realtime_pacing_holds_simulated_time_to_the_clock(project_fmus, factor):
    # 0.6 s of wall clock at every factor: the 0.15 s run at 4x missed the median once in a full suite and
    # once in 43 runs with the other core busy; over 0.6 s one stall of the machine is a smaller part
    pacer = RealTimePacer(factor)
    desc = load_system(PAPER_B, stop_time=0.6 * factor)
    started = time.perf_counter()
    execute(desc, observers=[pacer])
    wall = time.perf_counter() - started
    assert wall >= 0.6 - 0.01
    summary = pacer.summary()
    assert summary["instants"] == round(300 * factor)
    # 2 ms held in a quiet suite and with the other core busy, but a full suite with both cores loaded by a
    # 2-worker report beside it measured 2.13 ms at 4x; 5 ms still fails a pacer that drifts behind the clock
    # (its lateness grows over the run) or sleeps a frame too long (16.7 ms)
    assert summary["median_lateness_s"] < 0.005
