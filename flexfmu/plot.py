"""Plots of a run (the chosen signals, one axis per unit) and the figure helpers the reports share."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from .master.result import Result


def pyplot() -> Any:
    """matplotlib.pyplot on the file-only Agg backend (imported on first use: plotting is optional)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def image_formats() -> dict[str, str]:
    """File suffix -> description of the image formats a plot can be written in."""
    from matplotlib.backend_bases import FigureCanvasBase

    return FigureCanvasBase.get_supported_filetypes()


def save_figure(fig: Any, out: Path, name: str, dpi: int = 100) -> str:
    """Lay out `fig`, write it to out/name, close it; returns `name` for the report's list of figures."""
    fig.tight_layout()
    fig.savefig(out / name, dpi=dpi)
    pyplot().close(fig)
    return name


def plot_result(result: Result, path: str | Path, signals: Sequence[str] | None = None,
                title: str | None = None) -> Path:
    """Write a PNG of `signals` (default: every recorded signal) against time, one axis per unit."""
    plt = pyplot()
    names = list(signals) if signals else list(result.signals)
    missing = [n for n in names if n not in result.signals]
    if missing:
        raise KeyError(f"cannot plot {', '.join(missing)}: not recorded (recorded: {', '.join(result.signals)})")
    by_unit: dict[str, list[str]] = {}
    for n in names:
        by_unit.setdefault(result.units.get(n) or "", []).append(n)
    fig, axes = plt.subplots(len(by_unit), 1, sharex=True, figsize=(9, 2.6 * len(by_unit) + 0.6), squeeze=False)
    for ax, (unit, group) in zip(axes[:, 0], by_unit.items()):
        for n in group:
            ax.step(result.time, result[n], where="post", label=n, linewidth=1.1)
        ax.set_ylabel(unit or "(no unit)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("time (s)")
    status = "" if result.ok else f"  [FAILED at t={result.failure.time:.4g} s]"
    fig.suptitle((title or result.system) + status)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path.parent, path.name, dpi=110)
    return path
