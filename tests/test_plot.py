"""The run's plot: the chosen signals against time, and the events the run printed as lines."""

from __future__ import annotations

import numpy as np

from flexfmu import plot
from flexfmu.master.result import Result


def test_each_event_is_a_dashed_line_on_every_axis_named_at_the_top(tmp_path, monkeypatch):
    t = np.linspace(0.0, 2.0, 201)
    result = Result("demo", t, {"a.x": np.sin(t), "b.flag": (t > 1.2).astype(float)}, {"a.x": "rad", "b.flag": ""})
    figures = []
    monkeypatch.setattr(plot, "save_figure", lambda fig, out, name, dpi=100: figures.append(fig) or name)
    plot.plot_result(result, tmp_path / "p.png", discrete=["b.flag"], events={"b.flag true": 1.21, "settled": 0.5})
    (fig,) = figures
    for ax in fig.axes:
        vertical = sorted(line.get_xdata()[0] for line in ax.get_lines() if line.get_linestyle() == "--")
        assert vertical == [0.5, 1.21]
    labels = [text.get_text() for text in fig.axes[0].texts]
    assert labels == ["settled (0.5 s)", "b.flag true (1.21 s)"]
    assert not fig.axes[1].texts  # named once, at the top
