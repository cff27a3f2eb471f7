"""Plots of a run (the chosen signals, one quantity per axis) and the figure helpers the reports share."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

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


# units shown in degrees with `degrees`: (unit, factor, shown unit)
_DEGREES = {"rad": (180 / 3.141592653589793, "deg"), "rad/s": (180 / 3.141592653589793, "deg/s")}


def plot_result(
    result: Result,
    path: str | Path,
    signals: Sequence[str] | None = None,
    title: str | None = None,
    degrees: bool = False,
    discrete: Sequence[str] = (),
    events: Mapping[str, float] = {},  # noqa: B006  # read only
) -> Path:
    """Write a PNG of `signals` (default: every recorded signal) against time: one quantity per
    axis, in its unit (angles in degrees with `degrees`), 'a.x+b.y' for signals of one quantity
    on one axis; the `discrete` ones (flags and counts) on low axes at the bottom. Each of `events`
    (what happened, at what time: a flag first true, a signal settled) is a dashed vertical line
    through every axis, named at the top."""
    plt = pyplot()
    groups = [g.split("+") for g in (signals or result.signals)]
    missing = [n for g in groups for n in g if n not in result.signals]
    if missing:
        raise KeyError(f"cannot plot {', '.join(missing)}: not recorded (recorded: {', '.join(result.signals)})")
    low = [g for g in groups if all(n in set(discrete) for n in g)]
    groups = [g for g in groups if g not in low] + low
    heights = [0.45 if g in low else 1.0 for g in groups]
    fig, axes = plt.subplots(
        len(groups),
        1,
        sharex=True,
        figsize=(9, 2.3 * sum(heights) + 0.8),
        squeeze=False,
        gridspec_kw={"height_ratios": heights},
    )
    for ax, group in zip(axes[:, 0], groups):
        units = []
        for n in group:
            unit = result.units.get(n) or ""
            factor, shown = _DEGREES.get(unit, (1.0, unit)) if degrees else (1.0, unit)
            ax.step(result.time, result[n] * factor, where="post", linewidth=1.1, label=n)
            units.append(shown)
        shown = ", ".join(dict.fromkeys(u for u in units if u))
        ax.set_ylabel(
            (group[0] if len(group) == 1 else group[0].split(".", 1)[1]) + (f"\n({shown})" if shown else ""), fontsize=8
        )
        if len(group) > 1:
            ax.legend(loc="best", fontsize=7)
        ax.grid(True, alpha=0.3)
    _mark(axes[:, 0], events)
    axes[-1, 0].set_xlabel("time (s)")
    status = "" if result.failure is None else f"  [FAILED at t={result.failure.time:.4g} s]"
    fig.suptitle((title or result.system) + status)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path.parent, path.name, dpi=110)
    return path


def _mark(axes: Sequence[Any], events: Mapping[str, float]) -> None:
    """A dashed line at each event's time on every axis, its name at the top axis' upper edge."""
    for k, (label, t) in enumerate(sorted(events.items(), key=lambda e: e[1])):
        color = f"C{(k + 3) % 10}"
        for ax in axes:
            ax.axvline(t, color=color, linestyle="--", linewidth=0.9, alpha=0.8)
        axes[0].annotate(
            f"{label} ({t:.3g} s)",
            (t, 1.0),
            xycoords=("data", "axes fraction"),
            rotation=90,
            va="top",
            ha="right",
            fontsize=6,
            color=color,
        )
