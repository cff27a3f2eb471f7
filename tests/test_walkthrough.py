"""README's Quickstart and "Write your own component", followed literally with the installed package
(tests/conftest.py's `installed`), each from an empty folder: the walkthrough's files written as
README names and shows them, its commands and the Quickstart's run in a shell."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).parent.parent / "README.md"

pytestmark = pytest.mark.integration


def walkthrough() -> dict[str, str]:
    """name -> text of every block README names in the line before it ("`my_fmus/lag.py`:")."""
    blocks = dict(re.findall(r"^`([\w./]+)`[^\n]*:\n```\w*\n(.*?)```", README.read_text(), re.S | re.M))
    assert {"my_fmus/lag.py", "step_response.ssd", "test_lag.py", "commands.sh"} <= set(blocks), set(blocks)
    return blocks


def quickstart() -> str:
    """The commands of README's Quickstart, its first shell block."""
    section = README.read_text().split("## Quickstart", 1)[1]
    return re.search(r"```sh\n(.*?)```", section, re.S).group(1)


def test_readme_is_short():
    assert len(README.read_text().splitlines()) <= 250


def test_the_quickstart_runs_from_an_empty_folder(installed, tmp_path):
    commands = quickstart()
    assert "flexfmu info Sensor" in commands and "flexfmu run systems/paper_b/experiment1.ssd" in commands
    done = installed.run(["bash", "-e", "-c", commands], tmp_path, timeout=1200)
    cache = installed.cache / "flexfmu" / "build" / "fmus"
    assert f"16 FMUs in {cache} (" in done.stdout  # build says where it wrote
    assert f"{cache / 'Sensor.fmu'}: Sensor (FMI 2.0 co-simulation" in done.stdout  # info found it by name
    assert "the system that ships with flexfmu" in done.stderr
    assert "algebraic.mass_estimate: final 1.69" in done.stdout  # paper B's 1.69 kg payload, identified
    assert (tmp_path / "e1.csv").read_text().startswith("time,") and (tmp_path / "e1.png").read_bytes()[
        :4
    ] == b"\x89PNG"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["e1.csv", "e1.png"]  # nothing else written here


def test_the_write_your_own_component_walkthrough_runs_as_written(installed, tmp_path):
    for name, text in walkthrough().items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    done = installed.run(["bash", "-e", "-x", "commands.sh"], tmp_path, timeout=600)
    assert "1 passed" in done.stdout and "lag.y: final 1.99" in done.stdout
    assert (tmp_path / "build" / "Lag.fmu").is_file() and (tmp_path / "lag.png").read_bytes()[:4] == b"\x89PNG"
    assert '<ssd:Connector name="u" kind="input">' in (tmp_path / "step_response.ssd").read_text()
