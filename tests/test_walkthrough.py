"""README's "Write your own component", followed literally: its files written as they stand there,
its commands run in a shell, in an empty folder."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).parent.parent / "README.md"

pytestmark = pytest.mark.integration


def walkthrough() -> dict[str, str]:
    """name -> text of every block README marks `<!-- walkthrough: NAME -->`."""
    blocks = dict(re.findall(r"<!-- walkthrough: (\S+) -->\n```\w*\n(.*?)```", README.read_text(), re.S))
    assert {"my_fmus/lag.py", "step_response.ssd", "test_lag.py", "commands"} <= set(blocks)
    return blocks


def test_readme_is_short():
    assert len(README.read_text().splitlines()) <= 250


def test_the_write_your_own_component_walkthrough_runs_as_written(tmp_path):
    blocks = walkthrough()
    for name, text in blocks.items():
        if name != "commands":
            (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
            (tmp_path / name).write_text(text)
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    done = subprocess.run(
        ["bash", "-e", "-x", "-c", blocks["commands"]],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "1 passed" in done.stdout and "lag.y: final 1.99" in done.stdout
    assert (tmp_path / "build" / "Lag.fmu").is_file() and (tmp_path / "lag.png").read_bytes()[:4] == b"\x89PNG"
    assert '<ssd:Connector name="u" kind="input">' in (tmp_path / "step_response.ssd").read_text()
