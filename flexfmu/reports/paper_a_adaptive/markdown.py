"""report.md from the report's data, one function a section."""

from __future__ import annotations

from typing import Any

from .cases import AFTER_SWAP, CATCH, IMPULSE, LET_GO, RELEASE, SECOND_DROP, SECOND_HZ, SLEW_HZ, SLEW_RELEASE, STOP
from .targets import target_lines


def _cell(s: dict, scale: float = 1.0, unit: str = "s") -> str:
    """A statistic's median and worst over seeds."""
    return f"{s['median'] * scale:.2f} {unit} (worst {s['worst'] * scale:.2f})"


def _percent(s: dict) -> str:
    return f"{s['median']:+.1f} % (worst {s['worst']:.1f})"


def _after_swap(s: dict) -> str:
    """adaptation | frequency error | within 5 deg after the swap | payload from the swap + AFTER_SWAP"""
    return (
        f"{_cell(s['adaptation_delay'])} | {_percent(s['frequency_error_percent'])} | "
        f"{_cell(s['within_5_deg_after_swap'])} | {_cell(s['payload_after_swap_mm'], unit='mm')}"
    )


def _identification(data: dict[str, Any], table: list, seeds: int) -> list[str]:
    """The opening, the targets and the identification table."""
    md = [
        "# Paper A rebuilt: the self-tuning regulator",
        "",
        f"adaptive_drop over pendulum frequencies (sqrt(g/l)) x {seeds} noise seeds, {STOP:g} s each; "
        f"adaptive_disturbance over {seeds} seeds. Median (worst over seeds). Targets: adaptation at most 1.5 s "
        "after the release, identified frequency within 3 %, pendulum within 5 deg and payload within 2 mm from "
        f"the swap + {AFTER_SWAP:g} s (paper A, Fig. 16), no false adaptation. Sensor noise: vision 1 mm and 5 mrad "
        "at 60 Hz, 30 ms late; hub rate 2 mrad/s (systems/paper_a/*.ssv).",
        "",
        *target_lines(data),
        "## Identification and the pendulum",
        "",
        "| pendulum | runs | detection | adaptation | frequency error | pendulum within 5 deg, after the swap | "
        f"largest pendulum angle from swap + {AFTER_SWAP:g} s |",
        "|---|---|---|---|---|---|---|",
    ]
    for f, s, n in table:
        md.append(
            f"| {f:.2f} Hz | {n} | {_cell(s['detection_delay'])} | {_cell(s['adaptation_delay'])} | "
            f"{_percent(s['frequency_error_percent'])} | {_cell(s['within_5_deg_after_swap'])} | "
            f"{_cell(s['pendulum_after_swap_deg'], unit='deg')} |"
        )
    return md


def _between(data: dict[str, Any], seeds: int) -> list[str]:
    """The pendulums between the designed ones."""
    md: list[str] = []
    md += [
        "",
        f"Between those pendulums ({seeds} seeds each):",
        "",
        "| pendulum | adaptation | frequency error | pendulum within 5 deg, after the swap | "
        f"payload from swap + {AFTER_SWAP:g} s | largest pendulum angle from swap + {AFTER_SWAP:g} s |",
        "|---|---|---|---|---|---|",
    ]
    for f, s in data["between"].items():
        md.append(f"| {f:.3f} Hz | {_after_swap(s)} | {_cell(s['pendulum_after_swap_deg'], unit='deg')} |")
    return md


def _payload(table: list, quiet: dict, reference: dict, noise_free: dict) -> list[str]:
    """The payload, with and without noise, against the right design from the start."""
    md: list[str] = []
    md += [
        "",
        "## The payload",
        "",
        f"Largest |payload position| from the swap + {AFTER_SWAP:g} s to the end, with and without sensor noise; "
        "the same for the dynamic design of the true pendulum known from the start (pendulum_release, released "
        f"at the same time, same seeds; from the release + {2 + AFTER_SWAP:g} s, where the adaptive runs' swap + "
        f"{AFTER_SWAP:g} s lies); and the largest in the run's last 2 s.",
        "",
        f"| pendulum | from swap + {AFTER_SWAP:g} s | the same, no sensor noise | right design from the start | "
        "last 2 s | right design: last 2 s | right design, no sensor noise: last 2 s |",
        "|---|---|---|---|---|---|---|",
    ]
    for f, s, _n in table:
        ref, q = reference[f], quiet[f]
        md.append(
            f"| {f:.2f} Hz | {_cell(s['payload_after_swap_mm'], unit='mm')} | "
            f"{q['payload_after_swap_mm']['median']:.2f} mm | {_cell(ref['payload_after_swap_mm'], unit='mm')} | "
            f"{_cell(s['payload_error_mm'], unit='mm')} | {_cell(ref['payload_error_mm'], unit='mm')} | "
            f"{noise_free[f]['payload_error_mm']['median']:.2f} mm |"
        )
    return md


def _off_model(data: dict[str, Any]) -> list[str]:
    """A plant off the design model."""
    md: list[str] = []
    off = data["off_model"]
    md += [
        "",
        "## A plant off the design model",
        "",
        "The designs, the eq. 13 table and the swing correction all come from the fitted arm. Here the plant's arm "
        f"differs from it by a few per cent ({data['off_model_seeds']} seeds each, same sensor noise):",
        "",
        "| plant | pendulum | adaptation | frequency error | pendulum within 5 deg, after the swap | "
        f"payload from swap + {AFTER_SWAP:g} s |",
        "|---|---|---|---|---|---|",
    ]
    for name, by_hz in off.items():
        for f, s in by_hz.items():
            md.append(f"| {name} | {f:.2f} Hz | {_after_swap(s)} |")
    return md


def _notes(data: dict[str, Any], table: list) -> list[str]:
    """The disturbance test's count and how the columns are measured."""
    md: list[str] = []
    readapted = sum(1 for _, s, _ in table if s["readaptations"]["worst"] > 0)
    md += [
        "",
        f"Disturbance test: {data['disturbance']['false_adaptations']} false adaptations in "
        f"{data['disturbance']['runs']} runs. The supervisor keeps identifying after it adapts (below); in the "
        f"{sum(n for _, _, n in table)} drop runs, pendulums with a second, false adaptation in any seed: "
        f"{readapted} of {len(table)}.",
        "",
        "Detection and adaptation delays are after the release; 'within 5 deg' is the last time the pendulum is "
        "outside 5 deg, after the swap. A 45 deg swing runs slower than the linear closed loop, by c theta^2 with c "
        "measured on the nonlinear models (flexfmu/models/swing_calibration.py); the supervisor corrects for it "
        "from the mode's amplitude. Where the noise-free column is small and the right design from the start "
        "does no better, the payload error is the sensor noise's, not the swap's.",
        "",
    ]
    return md


def _readaptation(data: dict[str, Any]) -> list[str]:
    """Re-adaptation: caught, lengthened, let go again."""
    md: list[str] = []
    ra = data["readaptation"]
    md += [
        "## Re-adaptation: the pendulum caught, lengthened and let go again",
        "",
        f"systems/paper_a/adaptive_length_change.ssd ({data['readaptation_seeds']} seeds): 2.0 Hz dropped at "
        f"{RELEASE:g} s, caught at {CATCH:g} s, lengthened to {SECOND_HZ:g} Hz while held, dropped again at "
        f"{SECOND_DROP:g} s. The supervisor keeps identifying under the dynamic design (its table of the running "
        "design's roots on other pendulums) and counts only detections that move the payload by 2 mm or more and "
        "are damped at most 2 %.",
        "",
        "| adaptations | at the catch (false) | second adaptation, after the second drop | its frequency error | "
        "pendulum within 5 deg, after the second drop |",
        "|---|---|---|---|---|",
        f"| {ra['adaptations']['median']:.0f} (worst {ra['adaptations']['worst']:.0f}) | "
        f"{ra['at_the_catch']['worst']:.0f} | {_cell(ra['readaptation_delay'])} | "
        f"{_percent(ra['readapted_error_percent'])} | "
        f"{_cell(ra['within_5_deg_after_second_drop'])} |",
        "",
        "A pendulum caught again is not detected: under the dynamic design the locked plant leaves no lightly "
        "damped pole in the region (the design's pendulum estimate rings at 12-20 % damping), so the design for "
        "the pendulum stays in place; it holds the locked plant stable.",
        "",
    ]
    return md


def _relock(data: dict[str, Any]) -> list[str]:
    """Re-locking: caught and let go again."""
    md: list[str] = []
    rl, untold = data["relock"]["told"], data["relock"]["not told"]
    md += [
        "## Re-locking: the pendulum caught and let go again",
        "",
        f"systems/paper_a/adaptive_relock.ssd ({data['readaptation_seeds']} seeds): 2.0 Hz dropped at {RELEASE:g} s, "
        f"caught at {CATCH:g} s and held, let go at {LET_GO:g} s. A held pendulum cannot be identified (above), so "
        "the supervisor is told of the catch: its `pendulum_lock` input is wired to the signal that holds the "
        "pendulum. It brings back the rigid design while the pendulum is held and identifies it afresh, through "
        "the rigid design's table, once it is let go. 'Not told': the same catch in adaptive_length_change, whose "
        "supervisor keeps the dynamic design.",
        "",
        "| supervisor | adaptations | rigid design after the catch | false, while held | adaptation after the "
        "let-go | its frequency error | payload while held | payload after the let-go |",
        "|---|---|---|---|---|---|---|---|",
        f"| told | {rl['adaptations']['median']:.0f} (worst {rl['adaptations']['worst']:.0f}) | "
        f"{_cell(rl['rigid_after_catch'])} | {rl['false_while_held']['worst']:.0f} | "
        f"{_cell(rl['readaptation_delay'])} | {_percent(rl['readapted_error_percent'])} | "
        f"{_cell(rl['payload_while_held_mm'], unit='mm')} | {_cell(rl['payload_after_let_go_mm'], unit='mm')} |",
        f"| not told | {untold['adaptations']['median']:.0f} (worst {untold['adaptations']['worst']:.0f}) | - | "
        f"{untold['false_while_held']['worst']:.0f} | - | - | {_cell(untold['payload_while_held_mm'], unit='mm')} | "
        f"{_cell(untold['payload_after_let_go_mm'], unit='mm')} |",
        *[
            f"| {name} | {r['adaptations']['median']:.0f} (worst {r['adaptations']['worst']:.0f}) | "
            f"{_cell(r['rigid_after_catch'])} | {r['false_while_held']['worst']:.0f} | "
            f"{_cell(r['readaptation_delay'])} | {_percent(r['readapted_error_percent'])} | "
            f"{_cell(r['payload_while_held_mm'], unit='mm')} | {_cell(r['payload_after_let_go_mm'], unit='mm')} |"
            for name, r in data["relock"].items()
            if name.startswith("filter bank")
        ],
        "",
        "The filter bank rows: the same catch on adaptive_drop_filter_bank.ssd, as it ships (the first let-go "
        "found in the data) and told of the let-go: the pendulum let go at "
        f"{LET_GO:g} s as it was, or lengthened to {SECOND_HZ:g} Hz while held and let go at {SECOND_DROP:g} s "
        "(adaptive_length_change's scenario). Either way its supervisor is told of the catch, and so of the "
        "gripper's letting go again: it identifies from that sample, 1.3 s before it adapts.",
        "",
        "The payload columns are the largest |payload position| while held and from the let-go to the end. The "
        "switch's decaying torque difference (controller.bump_time_constant) is an impulse on the free rigid body, "
        "which the rigid design's soft position loop lets drift: it is 0.1 s for that reason "
        "(flexfmu/models/lqg_controller.py).",
        "",
    ]
    return md


def _filter_bank(data: dict[str, Any]) -> list[str]:
    """The filter bank in ESPRIT's place: its table."""
    md: list[str] = []
    fb = data["filter_bank"]
    md += [
        "## The filter bank in ESPRIT's place",
        "",
        "systems/paper_a/adaptive_drop_filter_bank.ssd: the same drop, with ESPRIT and the supervisor replaced by "
        "the FilterBankSupervisor (flexfmu/control/filter_bank.py). As it ships it finds the let-go in the data "
        "(`supervisor.let_go = detected`): a CUSUM of a locked-arm Kalman filter's innovations alarms, and from "
        "3 samples before the alarm it runs 65 Kalman filters, one per pendulum from 1.2 to 2.8 Hz, on the "
        "measured outputs and the commanded hub torque, with every state unknown at the start; 1.3 s later the "
        "least prediction error gives the swing's frequency, corrected for its amplitude as above. Told of the "
        "let-go (`supervisor.let_go = told`, the release signal), it starts at the release itself, and adapts "
        f"1.3 s after it by construction. {fb['seeds']} seeds for the {len(fb['drop'])} pendulums and those between; "
        f"{fb['few']} for the off-model plants and the slew.",
        "",
        "| case | pendulum | adaptation | frequency error | pendulum within 5 deg, after the swap | "
        f"payload from swap + {AFTER_SWAP:g} s | largest pendulum angle from swap + {AFTER_SWAP:g} s |",
        "|---|---|---|---|---|---|---|",
    ]
    rows = (
        [("drop", f, st) for f, st in fb["drop"].items()]
        + [("between", f, st) for f, st in fb["between"].items()]
        + [(name, f, st) for name, by_hz in fb["off_model"].items() for f, st in by_hz.items()]
        + [("told: drop", f, st) for f, st in fb["told"].items()]
        + [("told: between", f, st) for f, st in fb["told_between"].items()]
    )
    for case, f, st in rows:
        md.append(f"| {case} | {f:.3f} Hz | {_after_swap(st)} | {_cell(st['pendulum_after_swap_deg'], unit='deg')} |")
    filter_bank_noise_free = ", ".join(
        f"{q['payload_after_swap_mm']['median']:.2f} mm at {f:g} Hz" for f, q in fb["drop_noise_free"].items()
    )
    md += [
        "",
        f"Without sensor noise the payload from the swap + {AFTER_SWAP:g} s is {filter_bank_noise_free}: the swap comes "
        "earlier than ESPRIT's, on a swing as large, and the dynamic design's damping of it has not quite "
        f"settled {AFTER_SWAP:g} s later; the sensor noise adds the rest.",
    ]
    return md


def _handover(data: dict[str, Any]) -> list[str]:
    """The estimate at the swap: carried over or handed over."""
    fb = data["filter_bank"]
    md: list[str] = []
    handover = {
        "carried over (the default)": {"noisy": fb["drop"], "noise_free": fb["drop_noise_free"]},
        **fb["handover"],
    }
    md += [
        "",
        "The swap's transient against the estimate the new design starts from (flexfmu/models/lqg_controller.py): "
        "carried over coordinate by coordinate, the pendulum at zero; or handed over, the new design's estimator "
        "run over the last 0.5 s as a time-varying Kalman filter, the pendulum unknown at its start "
        f"(`handover_time`), its pendulum feedback optionally rising from zero (`handover_ramp`). {fb['seeds']} "
        f"seeds; each cell the worst of the {len(fb['drop'])} pendulums (for 'within 5 deg' the largest median) "
        "and which.",
        "",
        f"| estimate at the swap | payload from swap + {AFTER_SWAP:g} s | the same, no sensor noise | payload in the "
        f"{AFTER_SWAP:g} s after the swap | the same, no sensor noise | pendulum within 5 deg, after the swap | "
        f"largest pendulum angle from swap + {AFTER_SWAP:g} s |",
        "|---|---|---|---|---|---|---|",
    ]

    def worst(by_hz: dict, name: str, unit: str, stat: str = "worst") -> str:
        """The largest `stat` over the pendulums, and which one."""
        f = max(by_hz, key=lambda f: by_hz[f][name][stat])
        return f"{by_hz[f][name][stat]:.2f} {unit} ({f:g} Hz)"

    for label, h in handover.items():
        noisy, quiet_runs = h["noisy"], h["noise_free"]
        md.append(
            f"| {label} | {worst(noisy, 'payload_after_swap_mm', 'mm')} | "
            f"{worst(quiet_runs, 'payload_after_swap_mm', 'mm')} | {worst(noisy, 'payload_swap_throw_mm', 'mm')} | "
            f"{worst(quiet_runs, 'payload_swap_throw_mm', 'mm')} | "
            f"{worst(noisy, 'within_5_deg_after_swap', 's', 'median')} | "
            f"{worst(noisy, 'pendulum_after_swap_deg', 'deg')} |"
        )
    return md


def _filter_bank_slew_and_disturbance(data: dict[str, Any]) -> list[str]:
    """The filter bank's slew and disturbance test."""
    fb = data["filter_bank"]
    md: list[str] = []
    sl = fb["slew"]
    md += [
        "",
        f"Fig. 18's drop during the 60 cm slew ({SLEW_HZ:g} Hz let go at {SLEW_RELEASE:g} s, {fb['few']} seeds): "
        f"adapted {_cell(sl['adaptation_delay'])} after the let-go, {_percent(sl['frequency_error_percent'])} off; "
        f"pendulum within 5 deg {_cell(sl['within_5_deg_after_swap'])} after the swap; payload "
        f"{_cell(sl['payload_error_end_mm'], unit='mm')} from the command at the end.",
    ]
    dd, td = fb["disturbance"], fb["told_disturbance"]
    esprit_push = data["disturbance"]["after_the_push"]
    md += [
        "",
        f"Disturbance test on the same system ({fb['seeds']} seeds; the pendulum locked until it is let go "
        f"hanging still at 4 s, an impulse on the pad at {IMPULSE:g} s): {'no' if dd['false']['worst'] == 0 else 'a'} "
        f"false adaptation before the push; the push sets the free pendulum swinging, a let-go it finds: adapted "
        f"{_cell(dd['delay'])} after the push, {_percent(dd['error_percent'])} off. ESPRIT's supervisor on the same "
        f"test: {_cell(esprit_push['delay'])} after the push, {_percent(esprit_push['error_percent'])} off. Told of "
        f"the let-go, it adapted in {td['adapted']} of {td['runs']}: at the let-go the locked arm explains the "
        "samples as well as any free pendulum, and a push is no let-go it is told of.",
        "",
    ]
    return md


def _drop_and_slew(data: dict[str, Any], figures: list[str]) -> list[str]:
    """Fig. 18 and the figures."""
    md: list[str] = []
    slew = data["drop_and_slew"]
    md += [
        "## Fig. 18: drop and slew",
        "",
        f"The slew commands {slew['slew_cm']:.0f} cm; the hub sweeps {slew['hub_sweep_deg']:.1f} deg (the paper: "
        f"more than 40 deg). Adapted at {slew['adaptation_time']:.2f} s to {slew['identified_hz']:.2f} Hz "
        f"(true 2.00 Hz); pendulum within 5 deg from {slew['pendulum_within_5_deg_s']:.2f} s; payload "
        f"{slew['payload_error_end_mm']:.2f} mm from the command at the end. 60 cm at the pad of a 1.2 m arm is "
        "28.6 deg of rigid rotation: more than 40 deg needs an arm of at most 0.86 m, or a hub that leads the pad "
        "by 11 deg and more.",
        "",
        *[f"![{f}]({f})" for f in figures],
        "",
    ]
    return md


def markdown(
    data: dict[str, Any], table: list, quiet: dict, reference: dict, noise_free: dict, seeds: int, figures: list[str]
) -> str:
    """report.md from the tables' data and the figures' names: its sections in the order it reads."""
    sections = [
        _identification(data, table, seeds),
        _between(data, seeds),
        _payload(table, quiet, reference, noise_free),
        _off_model(data),
        _notes(data, table),
        _readaptation(data),
        _relock(data),
        _filter_bank(data),
        _handover(data),
        _filter_bank_slew_and_disturbance(data),
        _drop_and_slew(data, figures),
    ]
    return "\n".join(line for section in sections for line in section)
