"""Systems out to other tools (SSP archive) and real-time pacing for hardware in the loop."""

from __future__ import annotations

import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd

from flexfmu import load_system, run_system
from flexfmu.cli import main
from flexfmu.importer.errors import InputError
from flexfmu.master.observers import RealTimePacer
from flexfmu.master.run import execute
from flexfmu.ssp.export import export_ssp

PAPER_B = Path(__file__).parent.parent / "systems" / "paper_b" / "experiment1.ssd"


def test_ssp_export_reads_in_fmpy_and_runs_like_the_source(tmp_path, project_fmus):
    out = export_ssp(PAPER_B, tmp_path / "e1.ssp")
    with zipfile.ZipFile(out) as z:
        names = set(z.namelist())
    # a component with bound values gets its own copy of its FMU, starting from them (flexfmu/ssp/start_values.py)
    assert {
        "SystemStructure.ssd",
        "resources/GravityArm_arm.fmu",
        "resources/MotorServo.fmu",
        "resources/encoder.ssv",
    } <= names
    assert [e.name for e in read_ssd(str(out)).system.elements][:3] == ["trajectory", "motor", "arm"]
    a = run_system(out, stop_time=1.0, seed=3)
    b = run_system(PAPER_B, stop_time=1.0, seed=3)
    assert set(a.signals) == set(b.signals)
    for name in b.signals:
        np.testing.assert_array_equal(a[name], b[name])


def test_an_archive_s_extraction_belongs_to_the_loaded_system(tmp_path, project_fmus):
    """The folder an .ssp is extracted into lives while its system is loaded: removed when the
    system is closed (the end of a `with`), or when no description holds it any more."""
    import gc

    out = export_ssp(PAPER_B, tmp_path / "e1.ssp")
    with load_system(out, stop_time=0.02) as desc:
        folder = Path(desc.extracted.name)
        assert (folder / "SystemStructure.ssd").is_file()
        assert execute(desc).time[-1] == pytest.approx(0.02)
    assert not folder.exists()
    desc = load_system(out, stop_time=0.02)
    folder = Path(desc.extracted.name)
    del desc
    gc.collect()
    assert not folder.exists()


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
def test_realtime_pacing_holds_simulated_time_to_the_clock(tmp_path, project_fmus, factor):
    """The pacer never runs ahead of the clock, and it does not fall behind: its lateness does not
    grow over the run. Both hold on a busy machine, where single instants are late by whatever
    the scheduler does (a median of 10 ms was seen once with both cores loaded by a report beside
    the suite, 2 ms otherwise); how late it is on a quiet machine is `flexfmu run --realtime`'s
    printed figure, not a test's bound. A pacer that sleeps a frame too long (16.7 ms) or drifts
    (lateness growing by a step each instant) fails."""
    from flexfmu.ssp import ssd_writer as ssd

    # one light FMU, so that the run itself is many times faster than 4x real time even with the
    # other core busy (paper B experiment 1 steps at about 3x real time then, and must fall behind)
    system = ssd.write(
        tmp_path / "paced.ssd",
        [ssd.component("command", project_fmus["Scenario"], "0.002", table="0 0; 10 1", interpolation="linear")],
        stop=1.0,
    )
    pacer = RealTimePacer(factor)
    desc = load_system(system, stop_time=0.6 * factor)
    started = time.perf_counter()
    execute(desc, observers=[pacer])
    wall = time.perf_counter() - started
    assert wall >= 0.6 - 0.005  # never ahead of the clock
    summary = pacer.summary()
    assert summary["instants"] == round(300 * factor)
    late = np.array(pacer.lateness)
    third = len(late) // 3
    assert np.median(late[-third:]) - np.median(late[:third]) < 0.015  # no drift over the run
    assert np.median(late) < 0.015  # no frame (16.7 ms) slept too long
