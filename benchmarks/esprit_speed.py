"""ESPRIT time per update (target <= 1 ms): the EspritIdentifier model with its defaults (2 s
window at 60 Hz of three outputs and one input, 30 block rows, order up to 20, noise scaling of the
channels; and, for the trade-off, the earlier 20 rows and order up to 12: faster, but on recorded
drop windows, 10 seeds x 5 pendulums, its identified frequency was 2.7-7.8 % low (median) where the
defaults gave 0.3-1.6 %), and the adaptive drop system against real time (README's stepping target,
30x; here with the system's start-up in the wall time). The updates run with the BLAS threads an
FMU gives its model (one by default, flexfmu/fmi/blas.py).

Run: python benchmarks/esprit_speed.py [--updates 200]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
from _timing import best_wall

from flexfmu import build_fmus, run_system
from flexfmu.fmi import blas
from flexfmu.models import EspritIdentifier

SYSTEM = Path(__file__).resolve().parent.parent / "systems" / "paper_a" / "adaptive_drop.ssd"


def update_time(
    rows: int, max_order: int, updates: int, moving_reference: bool = True
) -> tuple[float, EspritIdentifier]:
    """Seconds per update of an EspritIdentifier holding a window of a noisy 2.1 Hz swing, with a
    reference step in the window (the inputs are projected out) or a constant reference."""
    rng = np.random.default_rng(0)
    model = EspritIdentifier()
    model.block_rows, model.max_order = rows, max_order
    model.initialize(0.0)
    for k in range(model.window):
        t = k / 60
        swing = [math.exp(-0.1 * t) * math.cos(2 * math.pi * 2.1 * t + i) for i in range(3)]
        model.reference = 1.0 if k >= 60 and moving_reference else 0.0
        model.payload_position_measured, model.payload_orientation_measured, model.hub_rate_measured = (
            0.01 * swing[0] + rng.normal(0, 0.001),
            0.05 * swing[1] + rng.normal(0, 0.005),
            0.5 * swing[2] + rng.normal(0, 0.002),
        )
        model.step(t, 1 / 60)
    model._update()
    started = time.perf_counter()
    for _ in range(updates):
        model._update()
    return (time.perf_counter() - started) / updates, model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--updates", type=int, default=200)
    args = parser.parse_args()
    blas.limit()  # the BLAS threads an FMU runs its model with (FLEXFMU_BLAS_THREADS, default 1)
    print(f"BLAS threads: {blas.threads() or 'as loaded'} (FLEXFMU_BLAS_THREADS)")
    for rows, max_order in ((30, 20), (20, 12)):  # the defaults; the earlier, faster and less accurate choice
        for moving in (True, False):
            per, model = update_time(rows, max_order, args.updates, moving)
            print(
                f"EspritIdentifier update, {model.window} samples x 3 outputs + 1 input "
                f"({'a reference step' if moving else 'constant reference'}), {rows} block rows, "
                f"order {model.order} (max {max_order}): {1000 * per:.2f} ms per update (target <= 1 ms)"
            )
    build_fmus()
    run_system(SYSTEM, stop_time=0.1)
    wall = best_wall(lambda: run_system(SYSTEM, stop_time=10.0), 3)  # the system's own stop time is 15 s
    print(
        f"adaptive drop, 10 s simulated: {wall:.2f} s with start-up, {10 / wall:.1f}x real time "
        "(README's stepping target: 30x)"
    )


if __name__ == "__main__":
    main()
