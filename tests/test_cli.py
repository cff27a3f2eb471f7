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
    done = subprocess.run(
        [
            Path(sys.executable).parent / "flexfmu",
            "run",
            str(DEMO),
            "--output",
            str(csv),
            "--plot",
            str(png),
            "--stop-time",
            "1",
        ],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    # the rate of running and the rate a user sees, start-up included
    found = re.search(
        r"simulated 1 s in ([0-9.]+) s of running \(([0-9.]+)x real time\), ([0-9.]+) s since the "
        r"command started \(([0-9.]+)x real time\)",
        done.stdout,
    )
    assert found, done.stdout
    running, whole = float(found.group(1)), float(found.group(3))
    assert whole > running and float(found.group(4)) == pytest.approx(1 / whole, rel=0.05, abs=0.06)
    # where the time went, phase by phase, adding up to the whole
    phases = re.search(
        r"python and flexfmu start ([0-9.]+) s, load system ([0-9.]+) s, instantiate ([0-9.]+) s, "
        r"initialize ([0-9.]+) s, step ([0-9.]+) s \(([0-9.]+)x real time\), terminate ([0-9.]+) s",
        done.stdout,
    )
    assert phases, done.stdout
    spent = [float(phases.group(i)) for i in (1, 2, 3, 4, 5, 7)]
    assert sum(spent) <= whole + 0.04 and sum(spent[2:]) <= running + 0.03
    assert float(phases.group(6)) >= float(found.group(2))  # stepping alone is faster than running
    assert csv.read_text().startswith("time,command.signal_1,")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_python_dash_m_flexfmu_is_the_same_command(tmp_path, project_fmus):
    done = subprocess.run(
        [sys.executable, "-m", "flexfmu", "run", str(DEMO), "--stop-time", "0.2"], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert "simulated 0.2 s" in done.stdout
    bad = subprocess.run(
        [sys.executable, "-m", "flexfmu", "run", str(tmp_path / "none.ssd")], capture_output=True, text=True
    )
    assert bad.returncode == 2 and "none.ssd" in bad.stderr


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


@pytest.mark.parametrize("raised", [KeyError("components"), ValueError("not enough values to unpack")])
def test_a_defect_of_flexfmu_is_not_called_bad_input(monkeypatch, capsys, raised):
    """A KeyError or ValueError from flexfmu's own code is a defect: exit 1 and a line that says so,
    and the traceback under --log-level debug; bad input (an InputError) is exit 2."""
    import flexfmu.cli.info

    def broken(args):
        raise raised

    monkeypatch.setattr(flexfmu.cli.info, "command", broken)
    assert main(["info", "Some.fmu"]) == 1
    said = capsys.readouterr().err
    assert "defect, not your input" in said and type(raised).__name__ in said and "problem in the input" not in said
    assert "Traceback" not in said
    assert main(["info", "Some.fmu", "--log-level", "debug"]) == 1
    assert "Traceback" in capsys.readouterr().err


def test_a_realtime_factor_that_is_no_number_above_0_is_refused_by_the_parser(capsys):
    system = Path(__file__).parent.parent / "systems" / "paper_b" / "experiment1.ssd"
    with pytest.raises(SystemExit) as stopped:
        main(["run", str(system), "--realtime", "0"])
    assert stopped.value.code == 2 and "argument --realtime: FACTOR '0'" in capsys.readouterr().err


def test_an_unknown_device_model_is_bad_input(capsys):
    assert main(["device", "no_such_model", "--port", "1"]) == 2
    assert "no model 'no_such_model'" in capsys.readouterr().err


def test_version_is_the_package_s(capsys):
    import flexfmu

    with pytest.raises(SystemExit) as stopped:
        main(["--version"])
    assert stopped.value.code == 0 and capsys.readouterr().out.strip() == f"flexfmu {flexfmu.__version__}"


def test_a_count_is_singular_for_one():
    from flexfmu.cli.common import count

    assert [count(1, "tick"), count(3, "tick"), count(0, "run"), count(2, "process", "processes")] == [
        "1 tick",
        "3 ticks",
        "0 runs",
        "2 processes",
    ]


def test_a_missing_system_names_the_shipped_systems_nearest_it(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # an empty folder: the name is no file here
    assert main(["validate", "paper_b/experimnt1.ssd"]) == 2
    said = capsys.readouterr().err
    assert "paper_b/experimnt1.ssd: file: no such file" in said and "a shipped system: paper_b/experiment1.ssd" in said
    assert main(["validate", "zzz.ssd"]) == 2
    assert "(the shipped systems are in " in capsys.readouterr().err


@pytest.mark.integration
def test_a_parameter_the_model_refuses_at_initialization_is_named_there(project_fmus, capsys):
    """The arm raises in its initialize, which runs at the master's first read in Initialization
    Mode: the failure says both, not a bare fmi2GetReal."""
    system = Path(__file__).parent.parent / "systems" / "paper_b" / "experiment1.ssd"
    assert main(["run", str(system), "--set", "arm.tip_mass=-3", "--stop-time", "0.1"]) == 1
    said = capsys.readouterr().err
    assert "component 'arm' failed in fmi2GetReal (in initialization mode) at t=0 s" in said
    assert "ValueError in initialize at t=0 s: tip mass -3.0 kg (tip_mass + added_mass) must be > 0" in said
