"""`flexfmu report paper-b`: paper B's Tables 2 to 4 and Figs 7 to 10 rebuilt from co-simulation.

Nine cases (experiment types 1-3 by the masses 1.150, 1.690, 2.930 kg) run over noise seeds at the
strain-gauge noise levels low, default and high; each run has the three identifiers side by side
on the same measurements. The runs go through flexfmu.sweep, so every run's signals are kept under
OUT/runs/ and a second report reuses the runs that completed. A convergence time is the time from which the estimate stays in the
band for the rest of the run ("reach and stay", as Table 2 defines it); the run lasts 5 s, so a
band not reached for good by then reads "> 5 s", as in the paper.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..plot import pyplot, save_figure

SYSTEMS = Path(__file__).resolve().parent.parent.parent / "systems" / "paper_b"
MASSES = (1.150, 1.690, 2.930)
EXPERIMENTS = (1, 2, 3)
BANDS = (0.10, 0.05, 0.02)
IDENTIFIERS = ("algebraic", "least_squares", "filtered_least_squares")
NOISE_LEVELS = {"low": 0.05 / 3, "default": 0.05, "high": 0.15}  # strain-gauge noise, N.m
ENCODERS = {"1024": 2 * math.pi / 1024, "4096": 2 * math.pi / 4096}
HORIZON = 5.0
CUTOFFS = (2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 39.0)

# The paper's numbers (s); None is "> 5 s".
PAPER_TABLE2 = {  # algebraic identifier: [experiment][mass] -> (10 %, 5 %, 2 %)
    1: {1.150: (0.57, 0.77, 1.08), 1.690: (0.33, 0.61, 1.27), 2.930: (0.29, 0.39, 0.58)},
    2: {1.150: (0.68, 0.84, 1.24), 1.690: (0.40, 0.65, 0.88), 2.930: (0.58, 0.73, 1.16)},
    3: {1.150: (0.022, 0.028, 0.030), 1.690: (0.036, 0.132, 0.238), 2.930: (0.048, 0.050, 0.196)},
}
PAPER_TABLE3 = {1.150: (0.90, 3.99), 1.690: (0.63, 4.61), 2.930: (0.65, 1.06)}  # time (s), error (%)
PAPER_TABLE4 = {  # plain least squares
    1: {1.150: (2.30, None, None), 1.690: (2.15, None, None), 2.930: (2.34, None, None)},
    2: {1.150: (1.30, 1.45, 2.94), 1.690: (1.30, 1.46, None), 2.930: (1.40, 1.42, 2.95)},
    3: {1.150: (1.92, 4.27, None), 1.690: (3.27, None, None), 2.930: (0.49, 3.70, None)},
}


def convergence_time(time: np.ndarray, estimate: np.ndarray, mass: float, band: float) -> float:
    """The first time from which |estimate − mass| ≤ band·mass holds to the end; inf if it does not."""
    outside = np.abs(np.asarray(estimate) - mass) > band * mass
    if not outside.any():
        return float(time[0])
    last = int(np.nonzero(outside)[0][-1])
    return float(time[last + 1]) if last + 1 < len(time) else math.inf


@dataclass(frozen=True)
class ConvergenceTime:
    """Sweep metric: the convergence time of one identifier into one band (true mass from the run's parameters)."""

    identifier: str
    band: float

    def __call__(self, result: Any, params: dict[str, Any]) -> float:
        return convergence_time(result.time, result[f"{self.identifier}.mass_estimate"], float(params["arm.tip_mass"]),
                                self.band)


@dataclass(frozen=True)
class FirstConvergence:
    """Sweep metric: time of the algebraic identifier's first convergence (eqs 17-18), or its error then (%)."""

    what: str  # "time" or "error_percent"

    def __call__(self, result: Any, params: dict[str, Any]) -> float:
        count = result["algebraic.convergence_count"]
        if not np.any(count > 0):
            return math.inf if self.what == "time" else math.nan
        first = int(np.argmax(count > 0))
        if self.what == "time":
            return float(result.time[first])
        mass = float(params["arm.tip_mass"])
        return float(100 * abs(result["algebraic.mass_estimate"][first] - mass) / mass)


METRICS: dict[str, Any] = {f"{i}:{int(100 * b)}": ConvergenceTime(i, b) for i in IDENTIFIERS for b in BANDS}
METRICS.update({"reset:time": FirstConvergence("time"), "reset:error_percent": FirstConvergence("error_percent")})
OUTPUTS = tuple(f"{i}.mass_estimate" for i in IDENTIFIERS) + ("algebraic.convergence_count",)


def run_sweeps(out: Path, seeds: int, workers: int, levels: tuple[str, ...], horizon: float,
               cutoff_seeds: int) -> list[dict]:
    """The report's runs, through flexfmu.sweep (resumable: a second report reuses finished runs)."""
    from ..sweeps import sweep

    plans = []  # (name, system, grid, seeds, case fields that the grid does not carry)
    for e in EXPERIMENTS:
        plans.append((f"experiment{e}", e, {"arm.tip_mass": MASSES,
                                            "strain_gauge.noise_std": [NOISE_LEVELS[lv] for lv in levels],
                                            "encoder.quantization": [ENCODERS["1024"]]}, seeds))
        plans.append((f"experiment{e}_4096", e, {"arm.tip_mass": MASSES,
                                                 "strain_gauge.noise_std": [NOISE_LEVELS["default"]],
                                                 "encoder.quantization": [ENCODERS["4096"]]}, seeds))
    plans.append(("cutoff", 1, {"arm.tip_mass": [2.930], "strain_gauge.noise_std": [NOISE_LEVELS["default"]],
                                "encoder.quantization": [ENCODERS["1024"]],
                                "filtered_least_squares.cutoff_frequency": [c for c in CUTOFFS if c != 10.0]},
                  cutoff_seeds))
    level_of = {v: k for k, v in NOISE_LEVELS.items()}
    encoder_of = {v: k for k, v in ENCODERS.items()}
    results = []
    for name, e, grid, n in plans:
        print(f"  {name}: {math.prod(len(v) for v in grid.values()) * n} runs")
        sw = sweep(SYSTEMS / f"experiment{e}.ssd", grid, n, out=out / "runs" / name, metrics=METRICS,
                   stop_time=horizon, outputs=OUTPUTS, workers=workers)
        for row in sw.rows:
            p, m = row["parameters"], row["metrics"]
            case = {"experiment": e, "mass": p["arm.tip_mass"], "seed": row["seed"],
                    "noise": level_of[p["strain_gauge.noise_std"]], "encoder": encoder_of[p["encoder.quantization"]],
                    "cutoff": p.get("filtered_least_squares.cutoff_frequency", 10.0), "run": row["run"],
                    "store": str(sw.out / "runs" / f"{row['run']}.npz")}
            if row["status"] != "ok":
                results.append({"case": case, "error": row["error"]})
                continue
            results.append({"case": case,
                            "times": {i: [m[f"{i}:{int(100 * b)}"] for b in BANDS] for i in IDENTIFIERS},
                            "reset": {"time": m["reset:time"], "error_percent": m["reset:error_percent"]}})
    return results


def _select(results: list[dict], **match: Any) -> list[dict]:
    return [r for r in results if "error" not in r and all(r["case"][k] == v for k, v in match.items())]


def _stats(values: list[float]) -> dict[str, float]:
    a = np.array(values, dtype=float)
    if a.size == 0:
        return {"median": math.nan, "q25": math.nan, "q75": math.nan, "n": 0}
    with np.errstate(invalid="ignore"):  # '> 5 s' is inf; percentiles between two infs are inf
        q25, med, q75 = (float(np.percentile(a, p, method="lower" if p < 50 else "higher" if p > 50 else "linear"))
                         for p in (25, 50, 75))
    return {"median": med if not math.isnan(med) else math.inf, "q25": q25, "q75": q75, "n": int(a.size)}


def _fmt(x: float | None) -> str:
    if x is None or (isinstance(x, float) and math.isinf(x)):
        return "> 5 s"
    if isinstance(x, float) and math.isnan(x):
        return "n/a"
    return f"{x:.3f} s" if x < 0.1 else f"{x:.2f} s"


def _cell(s: dict[str, float]) -> str:
    if s["n"] == 0:
        return "n/a"
    if math.isinf(s["median"]):
        return "> 5 s"
    hi = "> 5" if math.isinf(s["q75"]) else f"{s['q75']:.2f}"
    return f"{_fmt(s['median'])} ({s['q25']:.2f}–{hi})"


def summarise(results: list[dict], noise: str = "default", encoder: str = "1024") -> dict[str, Any]:
    table: dict[str, Any] = {}
    for ident in IDENTIFIERS:
        table[ident] = {}
        for e in EXPERIMENTS:
            for m in MASSES:
                runs = _select(results, experiment=e, mass=m, noise=noise, encoder=encoder, cutoff=10.0)
                table[ident][f"{e}/{m}"] = [_stats([r["times"][ident][i] for r in runs]) for i in range(len(BANDS))]
    reset = {}
    for m in MASSES:
        runs = _select(results, experiment=1, mass=m, noise=noise, encoder=encoder, cutoff=10.0)
        reset[str(m)] = {"time": _stats([r["reset"]["time"] for r in runs]),
                         "error_percent": _stats([r["reset"]["error_percent"] for r in runs])}
    return {"convergence": table, "reset": reset}


def _table(summary: dict, ident: str, paper: dict | None) -> list[str]:
    head = "| payload | " + " | ".join(f"type {e} {int(100 * b)} %" for e in EXPERIMENTS for b in BANDS) + " |"
    lines = [head, "|" + "---|" * (1 + len(EXPERIMENTS) * len(BANDS))]
    for m in MASSES:
        cells = [_cell(summary["convergence"][ident][f"{e}/{m}"][i]) for e in EXPERIMENTS for i in range(len(BANDS))]
        lines.append(f"| {m:.3f} kg, here | " + " | ".join(cells) + " |")
        if paper:
            lines.append(f"| {m:.3f} kg, paper | " + " | ".join(_fmt(paper[e][m][i]) for e in EXPERIMENTS
                                                             for i in range(len(BANDS))) + " |")
    return lines


def targets(summary: dict) -> list[dict[str, Any]]:
    rows = []
    alg, ls = summary["convergence"]["algebraic"], summary["convergence"]["least_squares"]
    for e in EXPERIMENTS:
        for m in MASSES:
            ours, paper = alg[f"{e}/{m}"][1]["median"], PAPER_TABLE2[e][m][1]
            t10_alg, t10_ls = alg[f"{e}/{m}"][0]["median"], ls[f"{e}/{m}"][0]["median"]
            ratio = math.inf if math.isinf(t10_ls) and not math.isinf(t10_alg) else (
                t10_ls / t10_alg if t10_alg > 0 else math.inf)
            rows.append({"experiment": e, "mass": m, "alg_5pct": ours, "paper_5pct": paper,
                         "alg_5pct_met": bool(ours <= paper), "ls_over_alg_10pct": ratio,
                         "speedup_met": bool(ratio >= 3)})
    return rows


def figs8_10_estimates(results: list[dict], out: Path) -> list[str]:
    plt = pyplot()

    names = []
    titles = {"algebraic": "algebraic identifier", "least_squares": "least squares",
              "filtered_least_squares": "least squares, 10 Hz prefilter"}
    for fig_no, e in zip((8, 9, 10), EXPERIMENTS):
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 8))
        for ax, ident in zip(axes, IDENTIFIERS):
            for m in MASSES:
                runs = [r for r in _select(results, experiment=e, mass=m, noise="default", encoder="1024",
                                           cutoff=10.0) if r["case"]["seed"] == 0]
                if not runs:
                    continue
                data = np.load(runs[0]["case"]["store"])
                line, = ax.plot(data["time"], data[f"signal:{ident}.mass_estimate"], linewidth=1,
                                label=f"estimate, {m:.2f} kg")
                ax.axhline(m, color=line.get_color(), linestyle="--", linewidth=0.8)
            ax.set_ylim(-0.5, 4.5)
            ax.set_ylabel("tip mass (kg)")
            ax.set_title(titles[ident], fontsize=9)
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=7, loc="lower right")
        axes[-1].set_xlabel("time (s)")
        fig.suptitle(f"Fig. {fig_no}: experiment type {e}, default noise, 1024-pulse encoder")
        names.append(save_figure(fig, out, f"fig{fig_no}_experiment{e}.png"))
    return names


def fig7_cutoff(sweep: dict[float, list[dict[str, float]]], reference: dict[str, Any], out: Path) -> str:
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(7, 4))
    cut = sorted(sweep)
    for i, b in enumerate(BANDS):
        y = [min(sweep[c][i]["median"], HORIZON + 0.5) for c in cut]
        ax.plot(cut, y, marker="o", label=f"filtered LS, {int(100 * b)} %")
    for name, stats in reference.items():
        ax.axhline(min(stats[0]["median"], HORIZON + 0.5), linestyle="--", linewidth=1, label=f"{name}, 10 %")
    ax.axhline(HORIZON, color="grey", linewidth=0.6)
    ax.text(cut[0], HORIZON + 0.05, "> 5 s (not reached)", fontsize=7, color="grey")
    ax.set_xlabel("prefilter cut-off (Hz)")
    ax.set_ylabel("convergence time (s)")
    ax.set_title("Fig. 7: convergence time against cut-off, 2.93 kg, experiment type 1")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return save_figure(fig, out, "fig7_cutoff.png")


def _json_safe(x: Any) -> Any:
    if isinstance(x, float) and (math.isinf(x) or math.isnan(x)):
        return None if math.isnan(x) else "inf"
    if isinstance(x, dict):
        return {str(k): _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    return x


def fig7_cutoff_sweep(results: list[dict]) -> dict[float, list[dict[str, float]]]:
    """Fig. 7's data: the filtered least squares' convergence times (each band) against the cut-off,
    experiment type 1 with m3, default noise."""
    return {c: [_stats([r["times"]["filtered_least_squares"][i]
                        for r in _select(results, experiment=1, mass=2.930, noise="default", encoder="1024", cutoff=c)])
                for i in range(len(BANDS))] for c in CUTOFFS}


def markdown(results: list[dict], errors: list[dict], summaries: dict[str, Any], main: dict[str, Any],
             goal: list[dict[str, Any]], figures: list[str], seeds: int, horizon: float,
             levels: tuple[str, ...]) -> str:
    """report.md: Tables 2-4 per noise level, the quadrature encoder, Table 3, the targets, the figures."""
    md = ["# Paper B rebuilt: tip-mass identification of a flexible link under gravity", "",
          f"{len(results)} co-simulations ({len(errors)} failed; every run's signals under runs/), "
          f"{seeds} noise seeds per case, horizon "
          f"{horizon:g} s. Cells: median convergence time over seeds (interquartile range). A convergence "
          "time is when the estimate reaches its band around the true mass and stays in it to the end of the "
          "run; '> 5 s' means it did not. Encoder 1024 pulses/rev counted once per pulse (6.14 mrad); strain "
          "gauge noise (standard deviation) low 0.017, default 0.05, high 0.15 N.m, offset 0.02 N.m. "
          "Plant and identifiers: systems/paper_b/*.ssd.", ""]
    for level in levels:
        s = summaries[level]
        md += [f"## Table 2: algebraic identifier, noise {level}", "", *_table(s, "algebraic", PAPER_TABLE2), ""]
        md += [f"## Table 4: least squares, noise {level}", "", *_table(s, "least_squares", PAPER_TABLE4), ""]
        md += [f"### Least squares with a 10 Hz Butterworth prefilter, noise {level}", "",
               *_table(s, "filtered_least_squares", None), ""]
    md += ["## Encoder counting all quadrature edges (4096 steps/rev), default noise", "",
           *_table(summaries["default/4096"], "algebraic", PAPER_TABLE2), ""]
    md += ["## Table 3: convergence test (Δ = 0.015, M = 150) on experiment type 1, default noise", "",
           "| payload | first convergence here | paper | error here | paper |", "|---|---|---|---|---|"]
    for m in MASSES:
        r = main["reset"][str(m)]
        md.append(f"| {m:.3f} kg | {_cell(r['time'])} | {PAPER_TABLE3[m][0]:.2f} s | "
                  f"{r['error_percent']['median']:.2f} % ({r['error_percent']['q25']:.2f}–"
                  f"{r['error_percent']['q75']:.2f}) | {PAPER_TABLE3[m][1]:.2f} % |")
    md += ["", "## Targets (default noise, 1024-pulse encoder)", "",
           "| case | algebraic 5 % here | paper | met | LS 10 % / algebraic 10 % | ≥ 3 |", "|---|---|---|---|---|---|"]
    for g in goal:
        md.append(f"| type {g['experiment']}, {g['mass']:.3f} kg | {_fmt(g['alg_5pct'])} | {_fmt(g['paper_5pct'])} | "
                  f"{'yes' if g['alg_5pct_met'] else 'no'} | {g['ls_over_alg_10pct']:.1f} | "
                  f"{'yes' if g['speedup_met'] else 'no'} |")
    md += ["", "## Figures", "", *[f"![{f}]({f})" for f in figures], ""]
    if errors:
        md += ["## Failed runs", "", *[f"- {e['case']}: {e['error']}" for e in errors], ""]
    return "\n".join(md)


def report(out: Path, seeds: int = 20, workers: int | None = None, levels: tuple[str, ...] = tuple(NOISE_LEVELS),
           horizon: float = HORIZON, cutoff_seeds: int = 5) -> Path:
    """Run everything and write report.md, the figures and paper_b.json into `out`: the sweeps, then
    each table and figure (summarise, targets, figs8_10_estimates, fig7_cutoff_sweep, fig7_cutoff)."""
    from ..packaging.builder import build_fmus

    out.mkdir(parents=True, exist_ok=True)
    build_fmus()  # once, before the workers start
    workers = workers or os.cpu_count() or 1
    results = run_sweeps(out, seeds, workers, levels, horizon, cutoff_seeds)
    errors = [r for r in results if "error" in r]
    summaries = {level: summarise(results, level) for level in levels}
    summaries["default/4096"] = summarise(results, "default", "4096")
    main = summaries["default"] if "default" in summaries else summaries[levels[0]]
    sweep = fig7_cutoff_sweep(results)
    refs = {"least squares": main["convergence"]["least_squares"]["1/2.93"],
            "algebraic": main["convergence"]["algebraic"]["1/2.93"]}
    figures = figs8_10_estimates(results, out) + [fig7_cutoff(sweep, refs, out)]
    goal = targets(main)
    (out / "report.md").write_text(markdown(results, errors, summaries, main, goal, figures, seeds, horizon, levels))
    (out / "paper_b.json").write_text(json.dumps(_json_safe({
        "summaries": summaries, "targets": goal, "cutoff_sweep": sweep, "errors": errors,
        "runs": results}), indent=1))
    return out / "report.md"
