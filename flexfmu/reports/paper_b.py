"""`flexfmu report paper-b`: paper B's Tables 2 to 4 and Figs 3 and 7 to 10 rebuilt from co-simulation.

Nine cases (experiment types 1-3 by the masses 1.150, 1.690, 2.930 kg) run over noise seeds at the
strain-gauge noise levels low, default and high, with the encoder read in quadrature (4096 counts
per revolution, systems/paper_b/encoder.ssv), and at default noise with the variants of what the
paper does not state: one count per pulse (1024), no quantization, a 50 ms hit, least squares'
difference spans, the paper's convergence test (Table 3). Each run has the three identifiers side by
side on the same measurements; each cell beyond 2x of the paper is listed with the variants in which
it is within 2x.
In experiment type 3 the identifiers take their first sample at the hit, as
systems/paper_b/experiment3.ssd binds (`identify_from`), and its times count from there, as the
paper's do; the same runs with `identify_from` set to 0 (weighing the link at rest before the hit,
our addition) are a variant the report runs explicitly and reports apart. The runs go through
flexfmu.sweep, so every run's signals are kept under OUT/runs/ and a second report reuses the runs
that completed. A convergence time is the time from which the estimate stays in the
band for the rest of the run ("reach and stay", as Table 2 defines it); the run lasts 5 s, so a
band not reached for good by then reads "> 5 s", as in the paper.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import project
from ..physics.gravity_link import SAMPLE_TIME, STIFFNESS
from ..plot import pyplot, save_figure

SYSTEMS = project.SYSTEMS / "paper_b"
MASSES = (1.150, 1.690, 2.930)
EXPERIMENTS = (1, 2, 3)
BANDS = (0.10, 0.05, 0.02)
IDENTIFIERS = ("algebraic", "least_squares", "filtered_least_squares")
NOISE_LEVELS = {"low": 0.05 / 3, "default": 0.05, "high": 0.15}  # strain-gauge noise, N.m
ENCODERS = {"4096": 4, "1024": 1}  # counts per pulse of the 1024-line encoder: quadrature (the default), one
IDEAL_LINES = 10**9  # an encoder of 1e9 lines (a count of 1.6e-9 rad): the runs without quantization
PAPER_TEST = {"algebraic.window": 150, "algebraic.delta": 0.015}  # the paper's convergence test (Table 3)
HIT_TIME = 0.2  # s, the hit of experiment type 3 (trajectory.hit_time in systems/paper_b/experiment3.ssd)
HORIZON = 5.0
CUTOFFS = (2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 39.0)
SPANS = (2, 5, 10, 15, 30)  # least squares' difference spans measured beside 1 and 20 (fewer seeds)
LONG_HIT = 0.05  # s, a contact five times the default 10 ms of systems/paper_b/experiment3.ssd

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


def within_factor_2(ours: float, paper: float | None) -> str:
    """Whether a cell is reproduced: both '> 5 s', or both finite and within a factor of 2."""
    paper = math.inf if paper is None else paper
    if math.isinf(ours) and math.isinf(paper):
        return "yes (both > 5 s)"
    if math.isinf(ours) or math.isinf(paper) or math.isnan(ours):
        return "not reproduced"
    ratio = ours / paper if paper > 0 else math.inf
    return f"x{ratio:.2f}" + ("" if 0.5 <= ratio <= 2 else " not reproduced")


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
    start: float = 0.0  # the identifier's identify_from where the sweep does not set it (the system's)

    def __call__(self, result: Any, params: Mapping[str, Any]) -> float:
        """Counted from the identifier's first sample (the hit, in experiment type 3)."""
        start = float(params.get(f"{self.identifier}.identify_from", self.start))
        return (
            convergence_time(
                result.time, result[f"{self.identifier}.mass_estimate"], float(params["arm.tip_mass"]), self.band
            )
            - start
        )


@dataclass(frozen=True)
class FirstConvergence:
    """Sweep metric: time of the algebraic identifier's first convergence (eqs 17-18), or its error then (%)."""

    what: str  # "time" or "error_percent"

    def __call__(self, result: Any, params: Mapping[str, Any]) -> float:
        count = result["algebraic.convergence_count"]
        if not np.any(count > 0):
            return math.inf if self.what == "time" else math.nan
        first = int(np.argmax(count > 0))
        if self.what == "time":
            return float(result.time[first])
        mass = float(params["arm.tip_mass"])
        return float(100 * abs(result["algebraic.mass_estimate"][first] - mass) / mass)


def metrics(experiment: int) -> dict[str, Any]:
    """The sweeps' metrics; experiment type 3's identifiers start at the hit, as its system binds."""
    start = HIT_TIME if experiment == 3 else 0.0
    found: dict[str, Any] = {f"{i}:{int(100 * b)}": ConvergenceTime(i, b, start) for i in IDENTIFIERS for b in BANDS}
    return {**found, "reset:time": FirstConvergence("time"), "reset:error_percent": FirstConvergence("error_percent")}


AT_REST = {f"{i}.identify_from": [0.0] for i in IDENTIFIERS}  # type 3 weighed from t = 0, at rest before the hit
OUTPUTS = tuple(f"{i}.mass_estimate" for i in IDENTIFIERS) + ("algebraic.convergence_count",)


def _plans(seeds: int, levels: tuple[str, ...], cutoff_seeds: int) -> list[tuple[str, int, dict, int]]:
    # long: the report's sweeps as a table, an entry each, in the order the report reads them
    """The report's sweeps: (name, experiment, grid, seeds)."""
    plans = []
    for e in EXPERIMENTS:
        # type 3: the identifiers start at the hit (experiment3.ssd binds identify_from), the run lasts the horizon after it
        plans.append(
            (
                f"experiment{e}",
                e,
                {
                    "arm.tip_mass": MASSES,
                    "strain_gauge.noise_std": [NOISE_LEVELS[lv] for lv in levels],
                    "encoder.counts_per_pulse": [ENCODERS["4096"]],
                },
                seeds,
            )
        )
        plans.append(
            (
                f"experiment{e}_1024",
                e,
                {
                    "arm.tip_mass": MASSES,
                    "strain_gauge.noise_std": [NOISE_LEVELS["default"]],
                    "encoder.counts_per_pulse": [ENCODERS["1024"]],
                },
                seeds,
            )
        )
        plans.append(
            (
                f"experiment{e}_span1",
                e,
                {
                    "arm.tip_mass": MASSES,
                    "strain_gauge.noise_std": [NOISE_LEVELS["default"]],
                    "least_squares.difference_span": [1],
                },
                seeds,
            )
        )
        if e != 3:  # what the encoder's counts cost: the same runs without quantization
            plans.append(
                (
                    f"experiment{e}_ideal",
                    e,
                    {
                        "arm.tip_mass": MASSES,
                        "strain_gauge.noise_std": [NOISE_LEVELS["default"]],
                        "encoder.pulses_per_revolution": [IDEAL_LINES],
                    },
                    seeds,
                )
            )
    plans.append(
        (
            "experiment3_at_rest",
            3,
            {"arm.tip_mass": MASSES, "strain_gauge.noise_std": [NOISE_LEVELS["default"]], **AT_REST},
            seeds,
        )
    )
    plans.append(
        (
            "experiment1_paper_test",
            1,
            {
                "arm.tip_mass": MASSES,
                "strain_gauge.noise_std": [NOISE_LEVELS["default"]],
                **{k: [v] for k, v in PAPER_TEST.items()},
            },
            seeds,
        )
    )
    for e in EXPERIMENTS:
        plans.append(
            (
                f"experiment{e}_spans",
                e,
                {
                    "arm.tip_mass": MASSES,
                    "strain_gauge.noise_std": [NOISE_LEVELS["default"]],
                    "least_squares.difference_span": list(SPANS),
                },
                cutoff_seeds,
            )
        )
    plans.append(
        (
            "experiment3_long_hit",
            3,
            {
                "arm.tip_mass": MASSES,
                "strain_gauge.noise_std": [NOISE_LEVELS["default"]],
                "trajectory.hit_duration": [LONG_HIT],
            },
            seeds,
        )
    )
    plans.append(
        (
            "cutoff",
            1,
            {
                "arm.tip_mass": [2.930],
                "strain_gauge.noise_std": [NOISE_LEVELS["default"]],
                "filtered_least_squares.cutoff_frequency": [c for c in CUTOFFS if c != 10.0],
            },
            cutoff_seeds,
        )
    )
    return plans


def run_sweeps(
    out: Path, seeds: int, workers: int, levels: tuple[str, ...], horizon: float, cutoff_seeds: int
) -> list[dict]:
    """The report's runs, through flexfmu.sweep (resumable: a second report reuses finished runs)."""
    from ..sweeps import sweep

    plans = _plans(seeds, levels, cutoff_seeds)
    level_of = {v: k for k, v in NOISE_LEVELS.items()}
    encoder_of = {v: k for k, v in ENCODERS.items()}

    def encoder(p: dict) -> str:
        if p.get("encoder.pulses_per_revolution", 1024) == IDEAL_LINES:
            return "ideal"
        return encoder_of[p.get("encoder.counts_per_pulse", ENCODERS["4096"])]

    results = []
    for name, e, grid, n in plans:
        print(f"  {name}: {math.prod(len(v) for v in grid.values()) * n} runs")
        from_hit = e == 3 and grid.get("algebraic.identify_from") != [0.0]
        stop = horizon + (HIT_TIME if from_hit else 0.0)
        sw = sweep(
            SYSTEMS / f"experiment{e}.ssd",
            grid,
            n,
            out=out / "runs" / name,
            metrics=metrics(e),
            stop_time=stop,
            outputs=OUTPUTS,
            workers=workers,
        )
        for row in sw.rows:
            p, m = row["parameters"], row["metrics"]
            case = {
                "experiment": e,
                "mass": p["arm.tip_mass"],
                "seed": row["seed"],
                "noise": level_of[p["strain_gauge.noise_std"]],
                "encoder": encoder(p),
                "cutoff": p.get("filtered_least_squares.cutoff_frequency", 10.0),
                "run": row["run"],
                "from_hit": from_hit,
                "span": p.get("least_squares.difference_span", 20),
                "hit": p.get("trajectory.hit_duration", 0.01),
                "test": "paper" if p.get("algebraic.window") == PAPER_TEST["algebraic.window"] else "ours",
                "store": str(sw.out / "runs" / f"{row['run']}.npz"),
            }
            if row["status"] != "ok":
                results.append({"case": case, "error": row["error"]})
                continue
            results.append(
                {
                    "case": case,
                    "times": {i: [m[f"{i}:{int(100 * b)}"] for b in BANDS] for i in IDENTIFIERS},
                    "reset": {"time": m["reset:time"], "error_percent": m["reset:error_percent"]},
                }
            )
    return results


def _select(results: list[dict], **match: Any) -> list[dict]:
    """The completed runs whose case matches; those of the paper's convergence test only when asked."""
    match.setdefault("test", "ours")
    match.setdefault("hit", 0.01)
    return [r for r in results if "error" not in r and all(r["case"][k] == v for k, v in match.items())]


def _stats(values: list[float]) -> dict[str, float]:
    a = np.array(values, dtype=float)
    if a.size == 0:
        return {"median": math.nan, "q25": math.nan, "q75": math.nan, "n": 0}
    with np.errstate(invalid="ignore"):  # '> 5 s' is inf; percentiles between two infs are inf
        q25, med, q75 = (
            float(np.percentile(a, p, method="lower" if p < 50 else "higher" if p > 50 else "linear"))
            for p in (25, 50, 75)
        )
    return {
        "median": med if not math.isnan(med) else math.inf,
        "q25": q25,
        "q75": q75,
        "max": float(np.max(a)),
        "n": int(a.size),
    }


def _fmt(x: float | None) -> str:
    if x is None or (isinstance(x, float) and math.isinf(x)):
        return "> 5 s"
    if isinstance(x, float) and math.isnan(x):
        return "n/a"
    return f"{x:.3f} s" if x < 0.1 else f"{x:.2f} s"


def _worst(s: dict[str, float]) -> float:
    return s.get("max", math.nan)


def _cell(s: dict[str, float]) -> str:
    if s["n"] == 0:
        return "n/a"
    if math.isinf(s["median"]):
        return "> 5 s"
    hi = "> 5" if math.isinf(s["q75"]) else f"{s['q75']:.2f}"
    return f"{_fmt(s['median'])} ({s['q25']:.2f}–{hi})"


def summarise(
    results: list[dict],
    noise: str = "default",
    encoder: str = "4096",
    at_rest: bool = False,
    span: int = 20,
    test: str = "ours",
    hit: float = 0.01,
) -> dict[str, Any]:
    """Median convergence times per identifier, case and band; `at_rest`: experiment type 3 with the
    identifiers started at t = 0 instead of at the hit; `test`: the convergence test of Table 3, ours
    (systems/paper_b/convergence_test.ssv) or the paper's."""
    table: dict[str, Any] = {}
    for ident in IDENTIFIERS:
        table[ident] = {}
        for e in EXPERIMENTS:
            for m in MASSES:
                runs = _select(
                    results,
                    experiment=e,
                    mass=m,
                    noise=noise,
                    encoder=encoder,
                    cutoff=10.0,
                    from_hit=e == 3 and not at_rest,
                    span=span,
                    hit=hit,
                )
                table[ident][f"{e}/{m}"] = [_stats([r["times"][ident][i] for r in runs]) for i in range(len(BANDS))]
    reset = {}
    for m in MASSES:
        runs = _select(
            results,
            experiment=1,
            mass=m,
            noise=noise,
            encoder=encoder,
            cutoff=10.0,
            from_hit=False,
            span=span,
            test=test,
        )
        reset[str(m)] = {
            "time": _stats([r["reset"]["time"] for r in runs]),
            "error_percent": _stats([r["reset"]["error_percent"] for r in runs]),
        }
    return {"convergence": table, "reset": reset}


def _table(summary: dict, ident: str, paper: dict | None) -> list[str]:
    head = "| payload | " + " | ".join(f"type {e} {int(100 * b)} %" for e in EXPERIMENTS for b in BANDS) + " |"
    lines = [head, "|" + "---|" * (1 + len(EXPERIMENTS) * len(BANDS))]
    for m in MASSES:
        cells = [_cell(summary["convergence"][ident][f"{e}/{m}"][i]) for e in EXPERIMENTS for i in range(len(BANDS))]
        lines.append(f"| {m:.3f} kg, here | " + " | ".join(cells) + " |")
        if paper:
            lines.append(
                f"| {m:.3f} kg, paper | "
                + " | ".join(_fmt(paper[e][m][i]) for e in EXPERIMENTS for i in range(len(BANDS)))
                + " |"
            )
            lines.append(
                f"| {m:.3f} kg, here / paper | "
                + " | ".join(
                    within_factor_2(summary["convergence"][ident][f"{e}/{m}"][i]["median"], paper[e][m][i])
                    for e in EXPERIMENTS
                    for i in range(len(BANDS))
                )
                + " |"
            )
    return lines


def agreement(summary: dict, ident: str, paper: dict) -> tuple[int, int]:
    """(cells reproduced within a factor of 2 or both '> 5 s', cells) of one table."""
    verdicts = [
        within_factor_2(summary["convergence"][ident][f"{e}/{m}"][i]["median"], paper[e][m][i])
        for e in EXPERIMENTS
        for m in MASSES
        for i in range(len(BANDS))
    ]
    return sum("not reproduced" not in v for v in verdicts), len(verdicts)


def variants(summaries: dict[str, Any], ident: str) -> dict[str, dict]:
    """The measured variants of what the paper does not give, per table: the encoder's reading, the
    hit's contact time and (least squares) the differentiation window."""
    out = {
        "1024 counts/rev": summaries["default/1024"],
        "no quantization": summaries["default/ideal"],
        f"{int(LONG_HIT * 1000)} ms hit": summaries["default/long_hit"],
    }
    if ident == "least_squares":
        for n in sorted((1, *SPANS)):
            out[f"span {n}"] = summaries[f"default/span{n}"]
    return out


def unreproduced(main: dict, summaries: dict[str, Any], ident: str, paper: dict) -> list[dict[str, Any]]:
    """Each cell of one table not within 2x of the paper, with the variants in which it is."""
    rows = []
    for e in EXPERIMENTS:
        for m in MASSES:
            for i, b in enumerate(BANDS):
                ours = main["convergence"][ident][f"{e}/{m}"][i]["median"]
                if "not reproduced" not in within_factor_2(ours, paper[e][m][i]):
                    continue
                found = [
                    name
                    for name, s in variants(summaries, ident).items()
                    if "not reproduced"
                    not in within_factor_2(s["convergence"][ident][f"{e}/{m}"][i]["median"], paper[e][m][i])
                ]
                rows.append(
                    {
                        "experiment": e,
                        "mass": m,
                        "band": b,
                        "ours": ours,
                        "paper": paper[e][m][i],
                        "reproduced_with": found,
                    }
                )
    return rows


def targets(summary: dict) -> list[dict[str, Any]]:
    rows = []
    alg, ls = summary["convergence"]["algebraic"], summary["convergence"]["least_squares"]
    for e in EXPERIMENTS:
        for m in MASSES:
            ours, paper = alg[f"{e}/{m}"][1]["median"], PAPER_TABLE2[e][m][1]
            t10_alg, t10_ls = alg[f"{e}/{m}"][0]["median"], ls[f"{e}/{m}"][0]["median"]
            # an LS that never converges gives no ratio: "not reproduced", never "met"
            ratio = t10_ls / t10_alg if math.isfinite(t10_ls) and 0 < t10_alg < math.inf else math.nan
            rows.append(
                {
                    "experiment": e,
                    "mass": m,
                    "alg_5pct": ours,
                    "paper_5pct": paper,
                    "alg_5pct_met": bool(ours <= 0.84),
                    "ls_over_alg_10pct": ratio,
                    "speedup_met": bool(math.isfinite(ratio) and ratio >= 3),
                }
            )
    return rows


def figs8_10_estimates(results: list[dict], out: Path) -> list[str]:
    plt = pyplot()

    names = []
    titles = {
        "algebraic": "algebraic identifier",
        "least_squares": "least squares",
        "filtered_least_squares": "least squares, 10 Hz prefilter",
    }
    for fig_no, e in zip((8, 9, 10), EXPERIMENTS):
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 8))
        for ax, ident in zip(axes, IDENTIFIERS):
            for m in MASSES:
                runs = [
                    r
                    for r in _select(
                        results,
                        experiment=e,
                        mass=m,
                        noise="default",
                        encoder="4096",
                        cutoff=10.0,
                        from_hit=e == 3,
                        span=20,
                    )
                    if r["case"]["seed"] == 0
                ]
                if not runs:
                    continue
                data = np.load(runs[0]["case"]["store"])
                (line,) = ax.plot(
                    data["time"], data[f"signal:{ident}.mass_estimate"], linewidth=1, label=f"estimate, {m:.2f} kg"
                )
                ax.axhline(m, color=line.get_color(), linestyle="--", linewidth=0.8)
            ax.set_ylim(-0.5, 4.5)
            ax.set_ylabel("tip mass (kg)")
            ax.set_title(titles[ident], fontsize=9)
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=7, loc="lower right")
        axes[-1].set_xlabel("time (s)")
        fig.suptitle(
            f"Fig. {fig_no}: experiment type {e}"
            + (" (identified from the hit at 0.2 s)" if e == 3 else "")
            + ", default noise, encoder 4096 counts/rev"
        )
        names.append(save_figure(fig, out, f"fig{fig_no}_experiment{e}.png"))
    return names


def fig3_signals(out: Path, seed: int = 0) -> str:
    """Fig. 3 from a co-simulated type-1 run (m2, default sensors): θt estimate (eq. 3), its first and
    second numerical derivatives at Ts (the paper's "important discontinuities" from the encoder),
    beside the central differences over ±20 samples that our least squares uses, and Γ."""
    from ..api import run_system

    plt = pyplot()
    r = run_system(
        SYSTEMS / "experiment1.ssd",
        stop_time=HORIZON,
        seed=seed,
        parameters={"arm.tip_mass": 1.690},
        outputs=["encoder.measured_angle", "strain_gauge.measured_value"],
    )
    t, gamma = r.time, r["strain_gauge.measured_value"]
    ts, c, n = SAMPLE_TIME, STIFFNESS, 20
    theta = r["encoder.measured_angle"] - gamma / c
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 9))
    axes[0].plot(t, np.degrees(theta), linewidth=1)
    axes[0].set_ylabel("θt estimate (deg)")
    axes[1].plot(t[1:], np.diff(theta) / ts, linewidth=0.6, label="difference over one sample")
    axes[1].plot(t[n:-n], (theta[2 * n :] - theta[: -2 * n]) / (2 * n * ts), linewidth=1.2, label="over ±20 samples")
    axes[1].set_ylabel("dθt/dt (rad/s)")
    axes[2].plot(t[1:-1], np.diff(theta, 2) / ts**2, linewidth=0.6, label="difference over one sample")
    axes[2].plot(
        t[n:-n],
        (theta[2 * n :] - 2 * theta[n:-n] + theta[: -2 * n]) / (n * ts) ** 2,
        linewidth=1.2,
        label="over ±20 samples",
    )
    axes[2].set_ylabel("d²θt/dt² (rad/s²)")
    axes[3].plot(t, gamma, linewidth=0.8)
    axes[3].set_ylabel("Γ (N.m)")
    axes[3].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=7)
    axes[2].legend(fontsize=7)
    fig.suptitle(
        "Fig. 3: signals of the identification, experiment type 1, 1.69 kg, 4096 counts/rev, strain gauge 0.05 N.m",
        fontsize=9,
    )
    return save_figure(fig, out, "fig3_signals.png")


def fig7_cutoff(sweep: dict[float, list[dict[str, float]]], reference: dict[str, Any], out: Path) -> str:
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(7, 4))
    cut = sorted(sweep)
    for i, b in enumerate(BANDS):
        y = [min(sweep[c][i]["median"], HORIZON + 0.5) for c in cut]
        ax.plot(cut, y, marker="o", label=f"filtered LS, {int(100 * b)} %")
    for k, (name, stats) in enumerate(reference.items()):
        ax.axhline(
            min(stats[0]["median"], HORIZON + 0.5),
            color=f"C{len(BANDS) + k}",
            linestyle="--",
            linewidth=1,
            label=f"{name}, 10 %",
        )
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
    return {
        c: [
            _stats(
                [
                    r["times"]["filtered_least_squares"][i]
                    for r in _select(
                        results, experiment=1, mass=2.930, noise="default", encoder="4096", cutoff=c, span=20
                    )
                ]
            )
            for i in range(len(BANDS))
        ]
        for c in CUTOFFS
    }


def markdown(
    results: list[dict],
    errors: list[dict],
    summaries: dict[str, Any],
    main: dict[str, Any],
    goal: list[dict[str, Any]],
    figures: list[str],
    seeds: int,
    horizon: float,
    levels: tuple[str, ...],
) -> str:
    # long: the report's prose, a paragraph per f-string in the order it reads; its figures come computed
    """report.md: Tables 2-4 per noise level with the paper's cells and their agreement, the 1024-count
    encoder, type 3 at rest, Table 3, the targets, the figures."""
    md = [
        "# Paper B rebuilt: tip-mass identification of a flexible link under gravity",
        "",
        f"{len(results)} co-simulations ({len(errors)} failed; every run's signals under runs/), "
        f"{seeds} noise seeds per case, horizon "
        f"{horizon:g} s. Cells: median convergence time over seeds (interquartile range). A convergence "
        "time is when the estimate reaches its band around the true mass and stays in it to the end of the "
        "run; '> 5 s' means it did not. Type 3 times count from the hit (the identifiers take their first "
        "sample there). Below each paper row: ours / paper, 'not reproduced' beyond a factor of 2 or where "
        "only one of the two converged. Encoder 1024 pulses/rev read in quadrature, 4096 counts/rev "
        "(1.53 mrad); strain gauge noise (standard deviation) low 0.017, default 0.05, high 0.15 N.m, "
        "offset 0.02 N.m. Least squares: central differences over ±20 samples "
        "(flexfmu/models/mass_identifiers.py says why). Plant and identifiers: systems/paper_b/*.ssd.",
        "",
    ]
    for level in levels:
        s = summaries[level]
        md += [f"## Table 2: algebraic identifier, noise {level}", "", *_table(s, "algebraic", PAPER_TABLE2), ""]
        md += [f"## Table 4: least squares, noise {level}", "", *_table(s, "least_squares", PAPER_TABLE4), ""]
        md += [
            f"### Least squares with a 10 Hz Butterworth prefilter, noise {level}",
            "",
            *_table(s, "filtered_least_squares", None),
            "",
        ]
    md += ["## Agreement with the paper (default noise)", "", "| table | cells within 2x or both > 5 s |", "|---|---|"]
    for name, ident, paper in (
        ("Table 2, algebraic", "algebraic", PAPER_TABLE2),
        ("Table 4, least squares", "least_squares", PAPER_TABLE4),
    ):
        ok, n = agreement(main, ident, paper)
        md.append(f"| {name} | {ok} of {n} |")
    md += [
        "",
        "Every noise level (the strain gauge's noise is the one sensor figure the paper does not give; "
        "this is its calibration against the paper's published times):",
        "",
        "| noise | Table 2 within 2x | Table 4 within 2x |",
        "|---|---|---|",
    ]
    for level in levels:
        md.append(
            f"| {level} ({NOISE_LEVELS[level]:.3f} N.m) | "
            + " | ".join(
                "{} of {}".format(*agreement(summaries[level], i, t))
                for i, t in (("algebraic", PAPER_TABLE2), ("least_squares", PAPER_TABLE4))
            )
            + " |"
        )
    md += [
        "",
        "## The cells not reproduced, and the measured variants that reproduce them",
        "",
        "Each cell of Tables 2 and 4 (default noise) beyond 2x of the paper, and the variants of what the paper "
        "does not state in which our median is within 2x: the encoder's reading (1024 counts/rev; no "
        f"quantization, types 1-2), the hit's contact ({int(LONG_HIT * 1000)} ms instead of 10 ms, type 3; "
        "during the contact the tip force lies outside eq. 1) and, for least squares, the window of the "
        f"numerical differences (spans {', '.join(map(str, (1, *SPANS)))} samples; spans other than 1 and 20 "
        f"over {summaries['default/span2']['convergence']['least_squares']['1/1.15'][0]['n']} seeds). A cell "
        "with none is not reproduced by anything measured here.",
        "",
        "| table | case | band | ours | paper | within 2x with |",
        "|---|---|---|---|---|---|",
    ]
    for name, ident, paper in (("2", "algebraic", PAPER_TABLE2), ("4", "least_squares", PAPER_TABLE4)):
        for row in unreproduced(main, summaries, ident, paper):
            md.append(
                f"| {name} | type {row['experiment']}, {row['mass']:.3f} kg | {int(100 * row['band'])} % | "
                f"{_fmt(row['ours'])} | {_fmt(row['paper'])} | {', '.join(row['reproduced_with']) or 'none'} |"
            )
    md += [
        "",
        "Least squares against the difference span: to 5 % with 1.690 kg in each type (the paper: type 1 "
        "> 5 s, type 2 1.46 s, type 3 > 5 s), and to 10 % in type 3 for each mass (the paper: 1.92 / 3.27 / "
        "0.49 s). No span makes type 1 miss 5 % while type 2 reaches it, as the paper's did. In type 3 the "
        "motor is blocked and the encoder still: θt'' is the strain-gauge noise differentiated twice, "
        "√6 σ / (c (N Ts)²), 12 rad/s² at N = 1 and 0.03 rad/s² at N = 20, against the hit's few rad/s². Long "
        "spans identify the static load at once, a span of 1 never; none gives the paper's spread between "
        "masses (0.49 to 3.27 s).",
        "",
        "| span | type 1, 5 % | type 2, 5 % | type 3, 5 % | type 3, 10 %: 1.150 / 1.690 / 2.930 kg |",
        "|---|---|---|---|---|",
    ]
    for n in sorted((1, 20, *SPANS)):
        table = summaries[f"default/span{n}" if n != 20 else "default"]["convergence"]["least_squares"]
        md.append(
            f"| {n} | "
            + " | ".join(_fmt(table[f"{e}/1.69"][1]["median"]) for e in EXPERIMENTS)
            + " | "
            + " / ".join(_fmt(table[f"3/{m}"][0]["median"]) for m in MASSES)
            + " |"
        )
    md += [
        "",
        "## Encoder counted once per pulse (1024 counts/rev, 6.14 mrad), default noise",
        "",
        "### Algebraic identifier",
        "",
        *_table(summaries["default/1024"], "algebraic", PAPER_TABLE2),
        "",
        "### Least squares",
        "",
        *_table(summaries["default/1024"], "least_squares", PAPER_TABLE4),
        "",
    ]
    md += [
        "## Least squares on differences over one sample (difference_span 1), default noise",
        "",
        "What 'numerical differentiation' at Ts gives: the encoder's counts put spikes of q/Ts² "
        "(383 rad/s² at 4096 counts) into θt'', and the noise in the regressor biases the estimate "
        "towards 0 kg in types 1 and 2. In type 3 the motor is blocked (no count changes) and θt'' holds "
        "the strain-gauge noise differentiated twice, √6 σ / (c Ts²) = 12 rad/s² at 0.05 N.m, against "
        "0.03 rad/s² over ±20 samples: there the default least squares identifies the static load "
        "within 2N samples (0.08 s), faster than the paper's 0.49-3.27 s, and this one not at all.",
        "",
        *_table(summaries["default/span1"], "least_squares", PAPER_TABLE4),
        "",
    ]
    md += [
        "## Without quantization (an encoder of 1e9 lines), default noise: the mass dependence",
        "",
        "The paper's times fall with the mass (type 1 to 5 %: 0.77 / 0.61 / 0.39 s). Ours hardly do with the "
        "4096-count encoder; without quantization they fall as the paper's: the encoder's counts, against a "
        "link deflection Γ/c of a few counts, set our time.",
        "",
        *_table(summaries["default/ideal"], "algebraic", PAPER_TABLE2),
        "",
    ]
    md += [
        f"## Type 3 with a {int(LONG_HIT * 1000)} ms contact, default noise",
        "",
        'The paper hit the link by hand ("gently hit"); its contact time is not given. During the contact '
        "the tip force is outside eq. 1, and the identification from the hit waits for it to end.",
        "",
        "### Algebraic identifier",
        "",
        *_table(summaries["default/long_hit"], "algebraic", PAPER_TABLE2),
        "",
    ]
    md += [
        "## Ours: type 3 identified from t = 0, weighing the link at rest before the hit",
        "",
        "Not the paper's experiment (its times describe the link perturbed by the hit): the static "
        "load alone gives the mass. Times from t = 0.",
        "",
        "| payload | algebraic 10 / 5 / 2 % | least squares 10 / 5 / 2 % |",
        "|---|---|---|",
    ]
    rest = summaries["default/at_rest"]["convergence"]
    for m in MASSES:
        md.append(
            f"| {m:.3f} kg | "
            + " | ".join(
                " / ".join(_fmt(x["median"]) for x in rest[i][f"3/{m}"]) for i in ("algebraic", "least_squares")
            )
            + " |"
        )
    md.append("")
    md += [
        "## Table 3: the convergence test on experiment type 1, default noise",
        "",
        "First time σ/|E| ≤ Δ over the last M estimates (eqs 17-18), and the estimate's error then. The "
        "paper's test is Δ = 0.015, M = 150; ours (systems/paper_b/convergence_test.ssv) is Δ = 0.02, "
        "M = 110, tuned by the paper's own rule (converge within half the 2 s move, error below 5 %) "
        "on replayed records; the ssv gives the measurements behind it.",
        "",
        "| payload | test | first convergence | error | paper: time | paper: error |",
        "|---|---|---|---|---|---|",
    ]
    for m in MASSES:
        for name, summary in (
            ("ours, Δ 0.02, M 110", main),
            ("paper's, Δ 0.015, M 150", summaries["default/paper_test"]),
        ):
            r = summary["reset"][str(m)]
            md.append(
                f"| {m:.3f} kg | {name} | {_cell(r['time'])} | {r['error_percent']['median']:.2f} % "
                f"(worst {_worst(r['error_percent']):.2f}) | {PAPER_TABLE3[m][0]:.2f} s | {PAPER_TABLE3[m][1]:.2f} % |"
            )
    md += [
        "",
        "## Targets (default noise, 4096 counts/rev): algebraic to 5 % in at most 0.84 s; LS 10 % / "
        "algebraic 10 % at least 3",
        "",
        "| case | algebraic 5 % here | paper | ≤ 0.84 s | LS 10 % / algebraic 10 % | ≥ 3 |",
        "|---|---|---|---|---|---|",
    ]
    for g in goal:
        ratio = "not reproduced (LS > 5 s)" if math.isnan(g["ls_over_alg_10pct"]) else f"{g['ls_over_alg_10pct']:.1f}"
        md.append(
            f"| type {g['experiment']}, {g['mass']:.3f} kg | {_fmt(g['alg_5pct'])} | {_fmt(g['paper_5pct'])} | "
            f"{'yes' if g['alg_5pct_met'] else 'no'} | {ratio} | {'yes' if g['speedup_met'] else 'no'} |"
        )
    md += ["", "## Figures", "", *[f"![{f}]({f})" for f in figures], ""]
    if errors:
        md += ["## Failed runs", "", *[f"- {e['case']}: {e['error']}" for e in errors], ""]
    return "\n".join(md)


def report(
    out: Path,
    seeds: int = 20,
    workers: int | None = None,
    levels: tuple[str, ...] = tuple(NOISE_LEVELS),
    horizon: float = HORIZON,
    cutoff_seeds: int = 5,
) -> Path:
    """Run everything and write report.md, the figures and paper_b.json into `out`: the sweeps, then
    each table and figure (summarise, targets, figs8_10_estimates, fig7_cutoff_sweep, fig7_cutoff)."""
    from ..packaging.builder import build_fmus

    out.mkdir(parents=True, exist_ok=True)
    build_fmus()  # once, before the workers start
    workers = workers or os.cpu_count() or 1
    results = run_sweeps(out, seeds, workers, levels, horizon, cutoff_seeds)
    errors = [r for r in results if "error" in r]
    summaries = {level: summarise(results, level) for level in levels}
    summaries["default/1024"] = summarise(results, "default", "1024")
    summaries["default/at_rest"] = summarise(results, "default", "4096", at_rest=True)
    summaries["default/span1"] = summarise(results, "default", "4096", span=1)
    summaries["default/ideal"] = summarise(results, "default", "ideal")
    summaries["default/paper_test"] = summarise(results, "default", "4096", test="paper")
    summaries["default/long_hit"] = summarise(results, "default", "4096", hit=LONG_HIT)
    for n in SPANS:
        summaries[f"default/span{n}"] = summarise(results, "default", "4096", span=n)
    main = summaries["default"] if "default" in summaries else summaries[levels[0]]
    sweep = fig7_cutoff_sweep(results)
    refs = {
        "least squares": main["convergence"]["least_squares"]["1/2.93"],
        "algebraic": main["convergence"]["algebraic"]["1/2.93"],
    }
    figures = [fig3_signals(out)] + figs8_10_estimates(results, out) + [fig7_cutoff(sweep, refs, out)]
    goal = targets(main)
    (out / "report.md").write_text(markdown(results, errors, summaries, main, goal, figures, seeds, horizon, levels))
    (out / "paper_b.json").write_text(
        json.dumps(
            _json_safe(
                {
                    "summaries": summaries,
                    "targets": goal,
                    "unreproduced": {
                        i: unreproduced(main, summaries, i, t)
                        for i, t in (("algebraic", PAPER_TABLE2), ("least_squares", PAPER_TABLE4))
                    },
                    "cutoff_sweep": sweep,
                    "errors": errors,
                    "runs": results,
                }
            ),
            indent=1,
        )
    )
    return out / "report.md"
