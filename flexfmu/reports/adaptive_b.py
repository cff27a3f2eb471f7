"""`flexfmu report adaptive-b`: the tip controller of paper B's arm, fixed, adaptive and oracle (issue 16).

Neither paper closes this loop; paper B leaves "an adaptive controller" as further work. The systems
are systems/paper_b/adaptive_pick_and_place.ssd (the arm holds 1.15 kg at 45 deg, grasps the rest of
its payload at 0.5 s and lifts it to 90 deg from 1.5 s to 3.5 s) and adaptive_release.ssd (it lowers
2.93 kg from 90 to 45 deg from 0.5 s to 2.5 s and lets 1.78 kg go at 1.5 s). Each is run with four
controllers, each a change of one connection into the same TipController:
  - fixed: no mass input, designed for the mass held at the start (wrong after the grasp);
  - algebraic: fed the algebraic identifier's estimate, used once it has converged (eqs 17-18);
  - least squares: fed the least-squares estimate;
  - oracle: fed the arm's true mass.
Per run: the tip-angle tracking error RMS during the move, and the residual vibration after it (peak
to peak of the tip angle, a straight line removed, from 0.5 s after the move to the end).
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import project
from ..plot import pyplot, save_figure
from .paper_b.markdown import figures_and_failures

if TYPE_CHECKING:
    from ..sweeps import Metric

SYSTEMS = project.SYSTEMS / "paper_b"
CONTROLLERS = {
    "fixed": "",
    "algebraic": None,
    "least_squares": "least_squares.mass_estimate",
    "oracle": "arm.actual_tip_mass",
}  # the source of the controller's mass_input (None: as in the file)
START_MASS = 1.15
FINAL_MASSES = (1.690, 2.200, 2.930)  # after the grasp (before the release): two of the paper's masses, an unseen one
CASES = {  # system: (move start, move end), s
    "adaptive_pick_and_place": (1.5, 3.5),
    "adaptive_release": (0.5, 2.5),
}
OUTPUTS = (
    "arm.tip_angle",
    "trajectory.angle_command",
    "controller.design_mass",
    "controller.redesigns",
    "algebraic.mass_estimate",
    "arm.actual_tip_mass",
)


def variant(system: Path, controller: str, out: Path) -> Path:
    """`system` with the controller's mass input taken from the source of `controller`, written to
    `out` (FMU and parameter-file paths made absolute, connectors declared)."""
    from ..ssp.connectors import complete_file

    source = CONTROLLERS[controller]
    text = system.read_text()
    mass = re.search(r'\n\s*<ssd:Connection startElement="algebraic" startConnector="mass_estimate"[^>]*/>', text)
    valid = re.search(r'\n\s*<ssd:Connection startElement="algebraic" startConnector="converged"[^>]*/>', text)
    if mass is None or valid is None:
        raise ValueError(f"{system}: no connection of algebraic.mass_estimate and .converged to the controller")
    if source is not None:
        text = text.replace(valid.group(0), "")
        if source == "":
            text = text.replace(mass.group(0), "")
        else:
            element, connector = source.split(".")
            text = text.replace(
                mass.group(0),
                mass.group(0).replace(
                    'startElement="algebraic" startConnector="mass_estimate"',
                    f'startElement="{element}" startConnector="{connector}"',
                ),
            )
    text = re.sub(
        r'source="([^"]+\.(?:fmu|ssv))"', lambda m: f'source="{(system.parent / m.group(1)).resolve()}"', text
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    complete_file(out)
    return out


def detrended_ptp(t: np.ndarray, y: np.ndarray) -> float:
    return float(np.ptp(y - np.polyval(np.polyfit(t, y, 1), t))) if len(t) > 2 else math.nan


@dataclass(frozen=True)
class Tracking:
    """Sweep metric: tip tracking error RMS (rad) from `start` to `end`."""

    start: float
    end: float

    def __call__(self, result: Any, params: Mapping[str, Any]) -> float:
        t = result.time
        e = result["arm.tip_angle"] - result["trajectory.angle_command"]
        during = (t >= self.start) & (t < self.end)
        return float(np.sqrt(np.mean(e[during] ** 2)))


@dataclass(frozen=True)
class Residual:
    """Sweep metric: residual vibration (rad peak to peak, a line removed) from `start` on."""

    start: float

    def __call__(self, result: Any, params: Mapping[str, Any]) -> float:
        after = result.time >= self.start
        return detrended_ptp(result.time[after], result["arm.tip_angle"][after])


@dataclass(frozen=True)
class Final:
    """Sweep metric: the last value of an output."""

    name: str

    def __call__(self, result: Any, params: Mapping[str, Any]) -> float:
        return float(result[self.name][-1])


def run_sweeps(out: Path, seeds: int, workers: int) -> list[dict]:
    from ..sweeps import sweep

    rows = []
    for system, (start, end) in CASES.items():
        metrics: dict[str, Metric] = {
            "tracking": Tracking(start, end),
            "residual": Residual(end + 0.5),
            "design_mass": Final("controller.design_mass"),
            "redesigns": Final("controller.redesigns"),
        }
        for controller in CONTROLLERS:
            path = variant(SYSTEMS / f"{system}.ssd", controller, out / "systems" / f"{system}_{controller}.ssd")
            grid = _grid(system)
            print(f"  {system}, {controller}: {len(grid) * seeds} runs")
            sw = sweep(
                path,
                grid,
                seeds,
                out=out / "runs" / f"{system}_{controller}",
                metrics=metrics,
                outputs=OUTPUTS,
                workers=workers,
            )
            rows += [_row(system, controller, sw.out, row) for row in sw.rows]
    return rows


def _grid(system: str) -> list[dict[str, Any]]:
    """The runs of a system: grasped, START_MASS to each final mass; released, each down to START_MASS."""
    if system == "adaptive_pick_and_place":
        return [
            {
                "arm.tip_mass": START_MASS,
                "controller.tip_mass": START_MASS,
                "gripper.table": f"0 0; 0.5 0; 0.5 {m - START_MASS!r}",
            }
            for m in FINAL_MASSES
        ]
    return [
        {"arm.tip_mass": m, "controller.tip_mass": m, "gripper.table": f"0 0; 1.5 0; 1.5 {START_MASS - m!r}"}
        for m in FINAL_MASSES
    ]


def _row(system: str, controller: str, out: Path, row: dict[str, Any]) -> dict[str, Any]:
    """One run of the sweep as the report keeps it: its case, and its metrics or error."""
    p = row["parameters"]
    changed = float(p["gripper.table"].split()[-1])
    mass = float(p["arm.tip_mass"]) + changed if system == "adaptive_pick_and_place" else float(p["arm.tip_mass"])
    case = {
        "system": system,
        "controller": controller,
        "seed": row["seed"],
        "mass": round(mass, 3),
        "store": str(out / "runs" / f"{row['run']}.npz"),
    }
    return {"case": case, **({"error": row["error"]} if row["status"] != "ok" else {"metrics": row["metrics"]})}


def summarise(rows: list[dict]) -> dict[str, Any]:
    """Medians over seeds per system, mass and controller."""
    table: dict[str, Any] = {}
    for system in CASES:
        for m in FINAL_MASSES:
            for c in CONTROLLERS:
                ok = [
                    r["metrics"]
                    for r in rows
                    if "metrics" in r
                    and r["case"]["system"] == system
                    and r["case"]["controller"] == c
                    and r["case"]["mass"] == round(m, 3)
                ]
                table[f"{system}/{m}/{c}"] = {
                    k: float(np.median([x[k] for x in ok])) if ok else math.nan
                    for k in ("tracking", "residual", "design_mass", "redesigns")
                } | {"n": len(ok)}
    return table


def targets(table: dict[str, Any]) -> list[dict[str, Any]]:
    """Issue 16's targets per system and mass: the algebraic-fed controller's residual vibration within
    20 % of the oracle's and at most 1/3 of the fixed one's, its tracking RMS within 20 % of the oracle's."""
    rows = []
    for system in CASES:
        for m in FINAL_MASSES:
            a, o, f = (table[f"{system}/{m}/{c}"] for c in ("algebraic", "oracle", "fixed"))
            rows.append(
                {
                    "system": system,
                    "mass": m,
                    "residual_vs_oracle": a["residual"] / o["residual"],
                    "residual_vs_fixed": a["residual"] / f["residual"],
                    "tracking_vs_oracle": a["tracking"] / o["tracking"],
                    "met": bool(
                        a["residual"] <= 1.2 * o["residual"]
                        and a["residual"] <= f["residual"] / 3
                        and a["tracking"] <= 1.2 * o["tracking"]
                    ),
                }
            )
    return rows


MASS_ERRORS = (0.5, 0.9, 1.1, 2.0)  # identified / true


def robustness() -> list[dict[str, Any]]:
    """The closed loop of the true plant under a design for a wrong mass: its largest pole modulus
    and the damping ratio of its link mode (the closed-loop pole nearest the designed link pole)."""
    from ..control.tip_design import closed_loop_poles, tip_design, z_to_s

    rows = []
    for m in (START_MASS, *FINAL_MASSES):
        plant = tip_design(m)
        designed_link = z_to_s(plant.poles[-2:])[0]
        for err in MASS_ERRORS:
            poles = closed_loop_poles(tip_design(m * err), plant)
            s = z_to_s(poles)
            link = s[np.argmin(np.abs(s - designed_link))]
            rows.append(
                {
                    "mass": m,
                    "error": err,
                    "max_modulus": float(np.max(np.abs(poles))),
                    "link_damping": float(-link.real / abs(link)),
                }
            )
    return rows


def figure(rows: list[dict], out: Path) -> str:
    """Tip tracking error of the four controllers, pick and place to 2.93 kg, seed 0."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for c in CONTROLLERS:
        run = next(
            (
                r
                for r in rows
                if "metrics" in r
                and r["case"]["system"] == "adaptive_pick_and_place"
                and r["case"]["controller"] == c
                and r["case"]["mass"] == 2.93
                and r["case"]["seed"] == 0
            ),
            None,
        )
        if run is None:
            continue
        data = np.load(run["case"]["store"])
        t = data["time"]
        err = 1e3 * (data["signal:arm.tip_angle"] - data["signal:trajectory.angle_command"])
        axes[0].plot(t, err, linewidth=0.9, label=c.replace("_", " "))
        axes[1].plot(t, data["signal:controller.design_mass"], linewidth=0.9, label=c.replace("_", " "))
    axes[1].plot(t, data["signal:arm.actual_tip_mass"], "k--", linewidth=0.8, label="true mass")
    axes[0].set_ylabel("tip angle − reference (mrad)")
    axes[1].set_ylabel("mass the controller uses (kg)")
    axes[1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(
        "Adaptive pick and place: 1.15 kg, 1.78 kg grasped at 0.5 s, lifted 45 to 90 deg from 1.5 s", fontsize=9
    )
    return save_figure(fig, out, "adaptive_pick_and_place.png")


def _tables(rows: list[dict], table: dict[str, Any], seeds: int) -> list[str]:
    """The opening, and each case's table of tracking and residual per controller."""
    errors = [r for r in rows if "error" in r]
    md = [
        "# Adaptive vibration control of paper B's arm from the identified tip mass",
        "",
        f"{len(rows)} co-simulations ({len(errors)} failed), {seeds} noise seeds per case, sensors as "
        "systems/paper_b (4096 counts/rev, 0.05 N.m). Cells: medians over seeds. Tracking: RMS of tip angle "
        "− reference during the move; residual: peak to peak of the tip angle from 0.5 s after the move "
        "(a line removed). Controllers: TipController (flexfmu/models/tip_controller.py), the link mode "
        "placed at ζ = 0.7 for the mass it is given; its mass from nowhere (fixed: the start mass), the "
        "algebraic identifier (once converged), least squares, or the true mass (oracle).",
        "",
    ]
    titles = {
        "adaptive_pick_and_place": "Pick and place: 1.15 kg held, the rest grasped at 0.5 s, lifted "
        "45 to 90 deg from 1.5 s to 3.5 s",
        "adaptive_release": "Release mid-move: the mass lowered 90 to 45 deg from 0.5 s to 2.5 s, all but "
        "1.15 kg let go at 1.5 s",
    }
    for system in CASES:
        md += [
            f"## {titles[system]}",
            "",
            "| mass | "
            + " | ".join(f"{c.replace('_', ' ')} tracking / residual (mrad)" for c in CONTROLLERS)
            + " | algebraic's final mass |",
            "|---|" + "---|" * (len(CONTROLLERS) + 1),
        ]
        for m in FINAL_MASSES:
            cells = [
                f"{1e3 * table[f'{system}/{m}/{c}']['tracking']:.3f} / {1e3 * table[f'{system}/{m}/{c}']['residual']:.3f}"
                for c in CONTROLLERS
            ]
            md.append(
                f"| {m:.2f} kg | "
                + " | ".join(cells)
                + f" | {table[f'{system}/{m}/algebraic']['design_mass']:.3f} kg |"
            )
        md.append("")
    return md


def _targets(goal: list[dict[str, Any]]) -> list[str]:
    """The targets, each case against them."""
    md: list[str] = []
    md += [
        "## Targets: algebraic-fed residual ≤ 1.2 × oracle and ≤ fixed / 3, tracking ≤ 1.2 × oracle",
        "",
        "| case | residual / oracle | residual / fixed | tracking / oracle | met |",
        "|---|---|---|---|---|",
    ]
    for g in goal:
        md.append(
            f"| {g['system']}, {g['mass']:.2f} kg | {g['residual_vs_oracle']:.2f} | {g['residual_vs_fixed']:.2f} | "
            f"{g['tracking_vs_oracle']:.2f} | {'yes' if g['met'] else 'no'} |"
        )
    return md


def _stability(margin: list[dict[str, Any]]) -> list[str]:
    """Stability with a wrong mass."""
    md: list[str] = []
    md += [
        "",
        "## Stability with a wrong mass (design for identified = error × true)",
        "",
        "Closed loop of the linear plant at the true mass under the design for the wrong one: largest pole "
        "modulus (below 1: stable) and the link mode's damping ratio (0.70 designed).",
        "",
        "| true mass | " + " | ".join(f"× {e:g}: largest pole modulus / ζ link" for e in MASS_ERRORS) + " |",
        "|---|" + "---|" * len(MASS_ERRORS),
    ]
    for m in (START_MASS, *FINAL_MASSES):
        cells = [f"{r['max_modulus']:.4f} / {r['link_damping']:.2f}" for r in margin if r["mass"] == m]
        md.append(f"| {m:.2f} kg | " + " | ".join(cells) + " |")
    return md


def _figures_and_failures(rows: list[dict], figures: list[str]) -> list[str]:
    """The figures, and the runs that failed."""
    return figures_and_failures(figures, [r for r in rows if "error" in r])


def markdown(
    rows: list[dict],
    table: dict[str, Any],
    goal: list[dict[str, Any]],
    margin: list[dict[str, Any]],
    figures: list[str],
    seeds: int,
) -> str:
    """report.md: its sections in the order it reads."""
    sections = [_tables(rows, table, seeds), _targets(goal), _stability(margin), _figures_and_failures(rows, figures)]
    return "\n".join(line for section in sections for line in section)


def report(out: Path, seeds: int = 20, workers: int | None = None) -> Path:
    from ..packaging.builder import build_fmus

    out.mkdir(parents=True, exist_ok=True)
    build_fmus()
    rows = run_sweeps(out, seeds, workers or os.cpu_count() or 1)
    table = summarise(rows)
    goal = targets(table)
    margin = robustness()
    figures = [figure(rows, out)]
    (out / "report.md").write_text(markdown(rows, table, goal, margin, figures, seeds))
    (out / "adaptive_b.json").write_text(
        json.dumps({"summary": table, "targets": goal, "robustness": margin, "runs": rows}, indent=1, default=str)
    )
    return out / "report.md"
