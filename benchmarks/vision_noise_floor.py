"""Where issue 15's payload and pendulum targets hold, against the vision position noise.

Paper A gives no sensor noise levels; ours are 1 mm and 5 mrad for the vision at 60 Hz and 2 mrad/s
for the hub rate (systems/paper_a/*.ssv). This co-simulates the adaptive drop, as `report
paper-a-adaptive` does (15 s runs, the pendulum let go at 2.2 s), for the nine pendulums from 1.5 to
2.5 Hz over noise seeds, with the vision position noise lowered step by step and the designs and the
other sensors as they are, for ESPRIT and the supervisor (adaptive_drop.ssd) and for the filter bank
told of the let-go (adaptive_drop_filter_bank.ssd). It prints, for each identifier and noise level,
the worst run's adaptation time, frequency error, and largest pendulum angle and |payload| from the
swap + 3 s, against the targets (1.5 s, 3 %, 5 deg, 2 mm), and the largest |payload| in the 3 s
after the swap (how far the swap throws it). --handover and --ramp set the controller's
handover_time and handover_ramp (flexfmu/models/lqg_controller.py; 0: the default, the estimate
carried over).

The runs are kept in --out (default results/vision_noise_floor): run it again and only the missing
ones are redone.

Run: python benchmarks/vision_noise_floor.py [--seeds 10] [--noise 1.0 0.9 0.8 0.7] [--handover 0.5]
     [--ramp 0.5] [--workers N]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from flexfmu import build_fmus
from flexfmu.control.roots import length_of
from flexfmu.reports.paper_a_adaptive.cases import BETWEEN_HZ, FILTER_BANK_OUTPUTS, FREQUENCIES, OUTPUTS
from flexfmu.reports.paper_a_adaptive.runs import drop_cases

# issue 15's targets (paper A, Fig. 16), against which this benchmark lowers the vision noise
TARGETS = {
    "adaptation_delay": 1.5,
    "frequency_error_percent": 3.0,
    "pendulum_after_swap_deg": 5.0,
    "payload_after_swap_mm": 2.0,
}

IDENTIFIERS = {  # name: (system, the signal whose rise is the detection, outputs)
    "ESPRIT and the supervisor": ("adaptive_drop.ssd", "esprit.detected", OUTPUTS),
    "filter bank, told of the let-go": ("adaptive_drop_filter_bank.ssd", "supervisor.identifying", FILTER_BANK_OUTPUTS),
}
UNITS = {
    "adaptation_delay": "s",
    "frequency_error_percent": "%",
    "pendulum_after_swap_deg": "deg",
    "payload_after_swap_mm": "mm",
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument(
        "--noise",
        type=float,
        nargs="+",
        default=[1.0, 0.9, 0.8, 0.7],
        help="vision position noise levels, mm (standard deviation at 60 Hz)",
    )
    parser.add_argument("--handover", type=float, default=0.0, help="controller.handover_time, s")
    parser.add_argument("--ramp", type=float, default=0.0, help="controller.handover_ramp, s")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--out", type=Path, default=Path("results") / "vision_noise_floor")
    args = parser.parse_args()
    if args.seeds < 1 or not args.noise or min(args.noise) < 0 or args.handover < 0 or args.ramp < 0:
        parser.error("give --seeds of at least 1, and noise levels, --handover and --ramp of 0 or more")
    controller = {"controller.handover_time": args.handover, "controller.handover_ramp": args.ramp}
    build_fmus()
    pendulums = sorted((*FREQUENCIES, *BETWEEN_HZ))
    print(
        f"{len(pendulums)} pendulums from {pendulums[0]} to {pendulums[-1]} Hz, {args.seeds} seeds each, handover "
        f"{args.handover:g} s, ramp {args.ramp:g} s; the worst run of each against issue 15's targets"
    )
    header = " | ".join(f"{name} <= {bound:g} {UNITS[name]}" for name, bound in TARGETS.items())
    header += " | payload_swap_throw_mm"
    for label, (system, detection, outputs) in IDENTIFIERS.items():
        print(f"\n{label} ({system}): vision position noise | {header}")
        for mm in args.noise:
            started = time.perf_counter()
            cases = {
                str(f): {"arm.pendulum_length": length_of(f), "vision_position.noise_std": mm / 1000, **controller}
                for f in pendulums
            }
            stats = drop_cases(
                args.out,
                f"{Path(system).stem}_{mm:g}mm_{args.handover:g}_{args.ramp:g}",
                cases,
                args.seeds,
                args.workers,
                system,
                detection,
                outputs,
            )
            cells = []
            for name, bound in TARGETS.items():
                worst = max(s[name]["worst"] for s in stats.values())
                cells.append(f"{worst:.2f} {UNITS[name]} {'met' if worst <= bound else 'missed'}")
            cells.append(f"{max(s['payload_swap_throw_mm']['worst'] for s in stats.values()):.1f} mm")
            print(f"  {mm:g} mm | " + " | ".join(cells) + f"   ({time.perf_counter() - started:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
