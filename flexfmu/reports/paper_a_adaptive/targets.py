"""The decided targets and the table that opens the report: each target against the measured runs."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...control.roots import length_of
from ..paper_a_lqg import SENSOR_NOISE
from .cases import AFTER_SWAP, SECOND_HZ, Pendulums

# issue 15's "Done when" (paper A, Fig. 16): at most, over every seed of every pendulum from 1.5 to 2.5 Hz
# The decided targets (docs/paper_a.md, "Targets"), each over every seed of every pendulum from 1.5 to
# 2.5 Hz (FREQUENCIES and BETWEEN_HZ). ESPRIT and the supervisor are the paper's method, held to 1.5x
# the paper's 1.8 s; the filter bank, our identifier beyond the paper, finds the let-go itself.
ADAPTATION_TARGETS = {
    "ESPRIT and the supervisor": {"adaptation_delay": 2.7, "frequency_error_percent": 6.0},
    "filter bank": {"adaptation_delay": 1.5, "frequency_error_percent": 3.0},
}
MEDIAN_RUN_TARGETS = {"payload_after_swap_mm": 2.0, "pendulum_after_swap_deg": 5.0}  # both identifiers
FILTER_BANK_WORST_RUN = {"payload_after_swap_mm": 2.5, "pendulum_after_swap_deg": 6.0}
SWAP_THROW_MM = 15.0  # the payload in the AFTER_SWAP s after the swap, every run
READAPTATION_ERROR_PERCENT = 3.0


_UNITS = {
    "adaptation_delay": "s",
    "frequency_error_percent": "%",
    "payload_after_swap_mm": "mm",
    "pendulum_after_swap_deg": "deg",
    "payload_swap_throw_mm": "mm",
}


def target_lines(data: dict[str, Any]) -> list[str]:
    """The report's first table: each decided target against ESPRIT and the supervisor and against
    the filter bank as it ships (let-go detected), the told filter bank beside them."""
    fb = data["filter_bank"]
    columns = {
        "ESPRIT and the supervisor": [*data["frequencies"].values(), *data["between"].values()],
        "filter bank, let-go detected (as shipped)": [*fb["drop"].values(), *fb["between"].values()],
        "filter bank, told of the let-go": [*fb["told"].values(), *fb["told_between"].values()],
    }
    return [
        "## Against the targets",
        "",
        f"Over {fb['seeds']} seeds of each of {Pendulums(**data['pendulums']).all_of_them()}. "
        "ESPRIT and the supervisor are the paper's "
        "method, held to 1.5 times the paper's 1.8 s; the filter bank is our identifier beyond the paper, and "
        "its targets hold as it ships, finding the let-go in the data; told of the let-go, it is shown beside. "
        "The sensor noise (1 mm, 5 mrad, 2 mrad/s) is ours: the paper gives none.",
        "",
        "| target | " + " | ".join(columns) + " |",
        "|---|" + "---|" * len(columns),
        *_measured_rows(columns),
        *_readaptation_rows(data),
        "",
        "The noise floor under these targets: with the right design from the start and no swap, the largest "
        f"|payload| from the release + {2 + AFTER_SWAP:g} s is "
        f"{max(r['payload_after_swap_mm']['worst'] for r in data['reference'].values()):.2f} mm in the worst "
        f"seed (the payload table), and the sensor noise keeps the 2.5 Hz pendulum swinging at "
        f"{pendulum_noise_deg(2.5):.2f} deg RMS (its design's closed loop, ClosedLoop.pendulum_noise_rms; "
        "`report paper-a-lqg` has the trade-off).",
        "",
    ]


def _measured_rows(columns: dict[str, list[dict[str, Any]]]) -> list[str]:
    """The targets' rows of the drops' metrics: each column's worst (or median) run, judged or
    (no bound: None) reported."""

    def row(label: str, name: str, stat: str, bounds: list[float | None]) -> str:
        cells = []
        for stats, bound in zip(columns.values(), bounds):
            value = max(s[name][stat] for s in stats)
            shown = f"{value:.2f} {_UNITS[name]}"
            cells.append(shown if bound is None else f"{shown}: {'met' if value <= bound else 'missed'}")
        return f"| {label} | " + " | ".join(cells) + " |"

    own = [ADAPTATION_TARGETS["ESPRIT and the supervisor"], *[ADAPTATION_TARGETS["filter bank"]] * 2]
    after = f"from the swap + {AFTER_SWAP:g} s"
    rows = [
        row(f"{label}: at most {' / '.join(f'{b[name]:g}' for b in own[:2])} {_UNITS[name]}", name, "worst",
            [b[name] for b in own])
        for name, label in (("adaptation_delay", "adaptation after the release, every run"),
                            ("frequency_error_percent", "identified frequency off by, every run"))
    ]  # fmt: skip
    for name, bound in MEDIAN_RUN_TARGETS.items():
        word = "payload" if name.startswith("payload") else "pendulum"
        rows.append(
            row(f"{word} {after}, the median run: at most {bound:g} {_UNITS[name]}", name, "median", [bound] * 3)
        )
    for name, bound in FILTER_BANK_WORST_RUN.items():
        word = "payload" if name.startswith("payload") else "pendulum"
        label = f"{word} {after}, the worst run: at most {bound:g} {_UNITS[name]} (the filter bank; ESPRIT's reported)"
        rows.append(row(label, name, "worst", [None, bound, bound]))
    label = f"payload in the {AFTER_SWAP:g} s after the swap, every run: at most {SWAP_THROW_MM:g} mm"
    return [*rows, row(label, "payload_swap_throw_mm", "worst", [SWAP_THROW_MM] * 3)]


def _readaptation_rows(data: dict[str, Any]) -> list[str]:
    """The targets' rows of identification again (after a re-lock, after a length change while
    held) and of false adaptations."""
    fb, relock = data["filter_bank"], data["relock"]

    def again(s: dict, judged: bool = True) -> str:
        """The worst delay and error of an identification again; judged against the filter bank's
        target, or (ESPRIT's, for which none is decided) reported."""
        delay, error = s["readaptation_delay"]["worst"], s["readapted_error_percent"]["worst"]
        if not math.isfinite(delay):
            return "not in every seed" + (": missed" if judged else "")
        shown = f"{delay:.2f} s after the let-go, {error:.1f} % off"
        return f"{shown}: {'met' if error <= READAPTATION_ERROR_PERCENT else 'missed'}" if judged else shown

    dist = data["disturbance"]
    second = sum(1 for s in data["frequencies"].values() if s["readaptations"]["worst"] > 0)
    false = [
        (
            dist["false_adaptations"] + second,
            f"{dist['false_adaptations']} in {dist['runs']} disturbance runs, a "
            f"second adaptation at {second} of {len(data['frequencies'])} pendulums",
        ),
        (
            fb["disturbance"]["false"]["worst"],
            f"{'none' if fb['disturbance']['false']['worst'] == 0 else 'some'} before the push, {fb['seeds']} runs",
        ),
        (
            fb["told_disturbance"]["adapted"],
            f"{fb['told_disturbance']['adapted']} in {fb['told_disturbance']['runs']} disturbance runs",
        ),
    ]
    return [
        f"| identified again after re-locking, every seed, within {READAPTATION_ERROR_PERCENT:g} % (the filter bank; "
        f"ESPRIT's reported; worst delay, error) | {again(relock['told'], False)} | {again(relock['filter bank'])} | "
        f"{again(relock['filter bank, told'])} |",
        f"| identified again after a length change while held, the same | {again(data['readaptation'], False)} | "
        f"{again(relock[f'filter bank, {SECOND_HZ:g} Hz let go'])} | "
        f"{again(relock[f'filter bank, told, {SECOND_HZ:g} Hz let go'])} |",
        "| false adaptations: none | " + " | ".join(f"{t}: {'met' if n == 0 else 'missed'}" for n, t in false) + " |",
    ]


def pendulum_noise_deg(hz: float) -> float:
    """RMS pendulum angle (deg) that the sensor noise leaves under the dynamic design of `hz`, on its plant."""
    from ...control.lqg import closed_loop, design

    d = design(length_of(hz))
    return math.degrees(float(np.linalg.norm(closed_loop(d, length_of(hz)).pendulum_noise_rms(d, SENSOR_NOISE))))
