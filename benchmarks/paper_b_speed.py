"""Paper B speed: the algebraic identifier's cost per sample (target <= 20 us; the paper's budget is
the 2 ms sample time) and experiment 1 against real time (target >= 20x).

Run: python benchmarks/paper_b_speed.py [--samples 50000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

from _timing import best_wall

from flexfmu import build_fmus, run_system
from flexfmu.models import AlgebraicMassIdentifier

SYSTEM = Path(__file__).resolve().parent.parent / "systems" / "paper_b" / "experiment1.ssd"


def identifier_per_sample(samples: int) -> float:
    idf = AlgebraicMassIdentifier()
    idf.initialize(0.0)
    started = time.perf_counter()
    for k in range(samples):
        t = k * 0.002
        idf.motor_angle = 0.8 + 0.1 * math.sin(3 * t)
        idf.coupling_torque = 12.0 + math.cos(3 * t)
        idf.update_outputs(t)
        idf.step(t, 0.002)
    return (time.perf_counter() - started) / samples


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--samples", type=int, default=50_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    build_fmus()
    per = min(identifier_per_sample(args.samples) for _ in range(args.repeat))
    print(f"algebraic identifier, plain Python model: {1e6 * per:.1f} us per sample (target <= 20 us)")
    run_system(SYSTEM, stop_time=0.1)  # warm-up
    wall = best_wall(lambda: run_system(SYSTEM, stop_time=5.0, seed=1), args.repeat)
    print(
        f"experiment 1 (8 FMUs, 2 ms, 5 s simulated): {wall:.2f} s wall, {5.0 / wall:.1f}x real time "
        f"(target >= 20x); {1e6 * wall / (2500 * 8):.0f} us per component per tick"
    )


if __name__ == "__main__":
    main()
