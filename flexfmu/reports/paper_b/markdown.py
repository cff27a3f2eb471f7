"""report.md from the report's data, one function a section."""

from __future__ import annotations

import math
from typing import Any

from .cases import EXPERIMENTS, LONG_HIT, MASSES, NOISE_LEVELS, PAPER_TABLE2, PAPER_TABLE3, PAPER_TABLE4, SPANS
from .summary import _cell, _fmt, _table, _worst, agreement, unreproduced, variants


def _opening_and_tables(
    results: list[dict],
    errors: list[dict],
    summaries: dict[str, Any],
    seeds: int,
    horizon: float,
    levels: tuple[str, ...],
) -> list[str]:
    """The opening, and Tables 2 and 4 (and the prefiltered least squares) per noise level."""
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
    return md


def _agreement(summaries: dict[str, Any], main: dict[str, Any], levels: tuple[str, ...]) -> list[str]:
    """How many cells agree with the paper, at default noise and at every level."""
    md: list[str] = []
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
        "Each measured variant as a whole configuration, every cell of the table in it (default noise; the "
        "list below takes, per cell, whichever variant reproduces it):",
        "",
        "| configuration | Table 2 within 2x | Table 4 within 2x |",
        "|---|---|---|",
        "| as shipped (4096 counts/rev, ±20 samples, 10 ms hit) | {} of {} | {} of {} |".format(
            *agreement(main, "algebraic", PAPER_TABLE2), *agreement(main, "least_squares", PAPER_TABLE4)
        ),
    ]
    table2, table4 = variants(summaries, "algebraic"), variants(summaries, "least_squares")
    for name, summary in table4.items():
        t2 = "{} of {}".format(*agreement(summary, "algebraic", PAPER_TABLE2)) if name in table2 else "- (the same)"
        md.append(f"| {name} | {t2} | " + "{} of {}".format(*agreement(summary, "least_squares", PAPER_TABLE4)) + " |")
    return md


def _unreproduced(summaries: dict[str, Any], main: dict[str, Any]) -> list[str]:
    """The cells not reproduced, and the measured variants that reproduce them."""
    md: list[str] = []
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
    return md


def _spans(summaries: dict[str, Any]) -> list[str]:
    """Least squares against the difference span."""
    md: list[str] = []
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
    return md


def _variants(summaries: dict[str, Any]) -> list[str]:
    """The measured variants: 1024 counts, one-sample differences, no quantization, a long hit."""
    md: list[str] = []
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
    return md


def _at_rest(summaries: dict[str, Any]) -> list[str]:
    """Type 3 identified from t = 0, the link at rest."""
    md: list[str] = []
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
    return md


def _table3(summaries: dict[str, Any], main: dict[str, Any]) -> list[str]:
    """Table 3: the convergence test."""
    md: list[str] = []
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
    return md


def _targets_and_figures(goal: list[dict[str, Any]], figures: list[str], errors: list[dict]) -> list[str]:
    """The targets, the figures and the failed runs."""
    md: list[str] = []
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
    return md + figures_and_failures(figures, errors)


def figures_and_failures(figures: list[str], errors: list[dict]) -> list[str]:
    """A report's closing sections: its figures, and the runs that failed (`case`, `error`)."""
    md = ["", "## Figures", "", *[f"![{f}]({f})" for f in figures], ""]
    if errors:
        md += ["## Failed runs", "", *[f"- {e['case']}: {e['error']}" for e in errors], ""]
    return md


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
    """report.md: Tables 2-4 per noise level with the paper's cells and their agreement, the 1024-count
    encoder, type 3 at rest, Table 3, the targets, the figures."""
    sections = [
        _opening_and_tables(results, errors, summaries, seeds, horizon, levels),
        _agreement(summaries, main, levels),
        _unreproduced(summaries, main),
        _spans(summaries),
        _variants(summaries),
        _at_rest(summaries),
        _table3(summaries, main),
        _targets_and_figures(goal, figures, errors),
    ]
    return "\n".join(line for section in sections for line in section)
