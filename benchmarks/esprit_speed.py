"""ESPRIT time per update (target <= 1 ms) on a 2 s window at 60 Hz of four signals, and the
adaptive drop system against real time (target >= 100x).

Run: python benchmarks/esprit_speed.py [--updates 200]
"""
from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from flexfmu import build_fmus, run_system
from flexfmu.control.esprit import esprit

from _timing import best_wall

SYSTEM = Path(__file__).resolve().parent.parent / "systems" / "paper_a" / "adaptive_drop.ssd"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--updates", type=int, default=200)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    t = np.arange(120) / 60
    y = np.column_stack([np.exp(-0.1 * t) * np.cos(2 * math.pi * 2.1 * t + k) + rng.normal(0, 0.01, t.size)
                         for k in range(3)])
    u = np.zeros((t.size, 1))
    u[60:] = 1.0
    esprit(y, u, 1 / 60)
    started = time.perf_counter()
    for _ in range(args.updates):
        esprit(y, u, 1 / 60)
    per = (time.perf_counter() - started) / args.updates
    print(f"ESPRIT, 120 samples x 3 outputs + 1 input, 20 block rows: {1000 * per:.2f} ms per update (target <= 1 ms)")
    build_fmus()
    run_system(SYSTEM, stop_time=0.1)
    wall = best_wall(lambda: run_system(SYSTEM), 3)
    print(f"adaptive drop, 10 s simulated: {wall:.2f} s, {10 / wall:.1f}x real time (target >= 100x)")


if __name__ == "__main__":
    main()
