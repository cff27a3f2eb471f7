"""The command line as a user meets it."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from flexfmu.cli import main

DEMO = Path(__file__).parent.parent / "systems" / "demo" / "sensor_chain.ssd"


def test_console_script_runs_the_demo_with_results_and_a_plot(tmp_path, project_fmus):
    csv, png = tmp_path / "r.csv", tmp_path / "r.png"
    done = subprocess.run([Path(sys.executable).parent / "flexfmu", "run", str(DEMO), "--output", str(csv),
                           "--plot", str(png), "--stop-time", "1"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    # the rate of running and the rate a user sees, start-up included
    found = re.search(r"simulated 1 s in ([0-9.]+) s of running \(([0-9.]+)x real time\), ([0-9.]+) s since the "
                      r"command started \(([0-9.]+)x real time\)", done.stdout)
    assert found, done.stdout
    running, whole = float(found.group(1)), float(found.group(3))
    assert whole > running and float(found.group(4)) == pytest.approx(1 / whole, rel=0.05, abs=0.06)
    assert csv.read_text().startswith("time,command.signal_1,")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_info_lists_variables_with_units_and_dependencies(project_fmus, capsys):
    assert main(["info", str(project_fmus["Sensor"])]) == 0
    out = capsys.readouterr().out
    line = next(l for l in out.splitlines() if l.startswith("measured_value"))
    assert "output" in line and "true_value" in line
    assert next(l for l in out.splitlines() if l.startswith("delay")).split()[5] == "s"


def test_validate_prints_the_step_grid(project_fmus, capsys):
    assert main(["validate", str(DEMO)]) == 0
    out = capsys.readouterr().out
    assert "base step 1/1500 s" in out and "slow_sensor" in out and "(25 ticks)" in out


def test_build_reports_up_to_date(project_fmus, capsys):
    assert main(["build", "Sensor"]) == 0
    assert "Sensor: up to date" in capsys.readouterr().out


def test_log_level_is_accepted_before_and_after_the_command(project_fmus):
    assert main(["--log-level", "error", "validate", str(DEMO)]) == 0
    assert main(["validate", str(DEMO), "--log-level", "debug"]) == 0
