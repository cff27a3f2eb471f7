"""Paper A speed: the pendulum-release system (PendulumArm, three Sensors, LqgController, Scenario)
against real time (target >= 100x) and against the same models stepped in a plain Python/numpy loop
at the same rates (target: co-simulation at most 2x the loop).

Run: python benchmarks/paper_a_speed.py [--stop-time 8] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from _timing import best_wall

from flexfmu import build_fmus, load_system, run_system
from flexfmu.models import LqgController, PendulumArm, Scenario, Sensor
from flexfmu.models.pendulum_loop import PendulumLoop

SYSTEM = Path(__file__).resolve().parent.parent / "systems" / "paper_a" / "pendulum_release.ssd"


def plain_loop(stop: float) -> float:
    """The models of the system, wired by hand (flexfmu.models.pendulum_loop): seconds for `stop`."""
    desc = load_system(SYSTEM)
    models = {
        "scenario": Scenario(),
        "arm": PendulumArm(),
        "vision_position": Sensor(),
        "vision_orientation": Sensor(),
        "hub_rate_sensor": Sensor(),
        "controller": LqgController(),
    }
    for name, model in models.items():
        for k, v in desc.components[name].parameters.items():
            setattr(model, k, v)
    loop = PendulumLoop(
        models["arm"],
        models["vision_position"],
        models["vision_orientation"],
        models["hub_rate_sensor"],
        models["controller"],
        models["scenario"],
    )
    loop.initialize()
    started = time.perf_counter()
    loop.run(stop)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--stop-time", type=float, default=8.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    build_fmus()
    run_system(SYSTEM, stop_time=0.1)

    cosim = best_wall(lambda: run_system(SYSTEM, stop_time=args.stop_time), args.repeat)
    setup = best_wall(lambda: run_system(SYSTEM, stop_time=1 / 300), args.repeat)  # parse, check, instantiate,
    # design the controller bank, one tick
    stepping = cosim - setup
    loop = min(plain_loop(args.stop_time) for _ in range(args.repeat))
    print(f"pendulum release, {args.stop_time:g} s simulated:")
    print(
        f"  co-simulation, whole run {cosim:.2f} s ({args.stop_time / cosim:.0f}x real time); set-up {setup:.2f} s; "
        f"stepping {stepping:.2f} s ({args.stop_time / stepping:.0f}x real time; target >= 100x)"
    )
    print(f"  plain model loop (models only, no FMI) {loop:.2f} s ({args.stop_time / loop:.0f}x real time)")
    print(f"  co-simulation stepping / plain loop = {stepping / loop:.2f} (target <= 2)")


if __name__ == "__main__":
    main()
