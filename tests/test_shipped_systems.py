"""Each shipped system, run as a user runs it (`flexfmu run FILE --seed N --output run.csv`, nothing
set; the command builds what it needs), gives the figure docs/systems.md quotes for it, within the
tolerance stated there: the median over seeds 0, 1 and 2. The figures are read from the page, so the
page and the files cannot part."""

from __future__ import annotations

import re
import statistics
from pathlib import Path

import numpy as np
import pytest

from flexfmu.cli import main
from flexfmu.reports.paper_b import convergence_time

PROJECT = Path(__file__).resolve().parent.parent
PAGE = PROJECT / "docs" / "systems.md"
RELEASE, HIT = 2.2, 0.2  # s: the pendulum's release in the paper A drops, the hit of paper B's type 3


def quoted() -> dict[str, tuple[float, float]]:
    """system -> (figure, tolerance), from the page's table."""
    rows = re.findall(r"^\| `([\w/]+\.ssd)` \| [^|]+ \| ([\d.]+) \| ([\d.]+) \|$", PAGE.read_text(), re.M)
    return {system: (float(figure), float(tolerance)) for system, figure, tolerance in rows}


def _adaptation(run: dict[str, np.ndarray]) -> float:
    return float(run["time"][np.argmax(run["supervisor.adapted"] > 0)] - RELEASE)


def _algebraic_5_percent(start: float):
    def figure(run: dict[str, np.ndarray]) -> float:
        mass = run["arm.actual_tip_mass"][-1]
        return convergence_time(run["time"], run["algebraic.mass_estimate"], mass, 0.05) - start

    return figure


FIGURES = {  # what each row of the page measures, from the run's CSV
    "paper_a/adaptive_drop.ssd": (_adaptation, ["supervisor.adapted"]),
    "paper_a/adaptive_drop_filter_bank.ssd": (_adaptation, ["supervisor.adapted"]),
    "paper_b/experiment1.ssd": (_algebraic_5_percent(0.0), ["algebraic.mass_estimate", "arm.actual_tip_mass"]),
    "paper_b/experiment1_model_exchange.ssd": (
        _algebraic_5_percent(0.0),
        ["algebraic.mass_estimate", "arm.actual_tip_mass"],
    ),
    "paper_b/experiment3.ssd": (_algebraic_5_percent(HIT), ["algebraic.mass_estimate", "arm.actual_tip_mass"]),
}


def test_the_page_quotes_a_figure_for_every_system_measured_here():
    assert set(quoted()) == set(FIGURES)


def _run(system: str, seed: int, signals: list[str], csv: Path) -> dict[str, np.ndarray]:
    arguments = ["run", str(PROJECT / "systems" / system), "--seed", str(seed), "--output", str(csv)]
    assert main([*arguments, *(a for s in signals for a in ("--signal", s))]) == 0
    data = np.genfromtxt(csv, delimiter=",", names=True, deletechars="", comments="#")
    return {name: np.asarray(data[name]) for name in data.dtype.names}


@pytest.mark.integration
@pytest.mark.parametrize("system", sorted(FIGURES))
def test_a_shipped_system_gives_the_figure_the_docs_quote(system, tmp_path):
    figure, tolerance = quoted()[system]
    measure, signals = FIGURES[system]
    values = [measure(_run(system, seed, signals, tmp_path / f"seed{seed}.csv")) for seed in range(3)]
    assert statistics.median(values) == pytest.approx(figure, abs=tolerance), values
