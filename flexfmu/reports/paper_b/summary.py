"""The sweeps' rows summarised per case, and set against the paper's cells."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...physics.gravity_link import SAMPLE_TIME
from .cases import BANDS, EXPERIMENTS, IDENTIFIERS, LONG_HIT, MASSES, PAPER_TABLE2, SPANS, within_factor_2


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


def _cell(s: dict[str, float], floor: float | None = None) -> str:
    """A cell: median (interquartile range); ', floor' where the median is the earliest estimate
    there can be (`floor`), which is no convergence time."""
    if s["n"] == 0:
        return "n/a"
    if math.isinf(s["median"]):
        return "> 5 s"
    hi = "> 5" if math.isinf(s["q75"]) else f"{s['q75']:.2f}"
    at_floor = floor is not None and abs(s["median"] - floor) < 1e-9
    return f"{_fmt(s['median'])} ({s['q25']:.2f}–{hi})" + (", floor" if at_floor else "")


def floor_of(summary: dict, ident: str) -> float | None:
    """The earliest time a least-squares estimate exists: its central differences over ±N samples
    need 2 N samples (2 N Ts: 0.080 s at N = 20), a start-up, not a convergence; None for the
    algebraic identifier, which estimates from its second sample."""
    if ident == "least_squares":
        return 2 * summary.get("span", 20) * SAMPLE_TIME
    if ident == "filtered_least_squares":
        return 2 * 20 * SAMPLE_TIME
    return None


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
    return {"convergence": table, "reset": reset, "span": span}


def _table(summary: dict, ident: str, paper: dict | None) -> list[str]:
    head = "| payload | " + " | ".join(f"type {e} {int(100 * b)} %" for e in EXPERIMENTS for b in BANDS) + " |"
    lines = [head, "|" + "---|" * (1 + len(EXPERIMENTS) * len(BANDS))]
    floor = floor_of(summary, ident)
    for m in MASSES:
        cells = [
            _cell(summary["convergence"][ident][f"{e}/{m}"][i], floor) for e in EXPERIMENTS for i in range(len(BANDS))
        ]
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
    if floor is not None and any(", floor" in line for line in lines):
        lines += [
            "",
            f"floor: the median is {_fmt(floor)}, the ±{round(floor / SAMPLE_TIME / 2)}-sample differences' start-up "
            "(2 N Ts), when the first estimate exists: the estimate is in the band from its first value on, which "
            "is no convergence time.",
        ]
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


def _json_safe(x: Any) -> Any:
    if isinstance(x, float) and (math.isinf(x) or math.isnan(x)):
        return None if math.isnan(x) else "inf"
    if isinstance(x, dict):
        return {str(k): _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    return x
