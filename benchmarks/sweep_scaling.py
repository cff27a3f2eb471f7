"""Sweep throughput with 1 and 2 workers (target parallel efficiency >= 80 %) and memory over 1000
runs through one process, without and with worker recycling (target: flat within 10 %).

Run: python benchmarks/sweep_scaling.py [--runs 40] [--memory-runs 1000]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from flexfmu import sweep

DEMO = Path(__file__).resolve().parent.parent / "systems" / "demo" / "sensor_chain.ssd"


def throughput(workers: int, runs: int, tmp: Path) -> float:
    started = time.perf_counter()
    sweep(
        DEMO,
        {"vision.noise_std": [0.0005]},
        runs,
        out=tmp / f"w{workers}",
        workers=workers,
        stop_time=1.0,
        progress=False,
    )
    return runs / (time.perf_counter() - started)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=40)
    parser.add_argument("--memory-runs", type=int, default=1000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        sweep(DEMO, {}, 1, out=tmp / "warm", workers=1, stop_time=0.1, progress=False, recycle=0)
        one, two = throughput(1, args.runs, tmp), throughput(2, args.runs, tmp)
        print(
            f"throughput, {args.runs} runs of 1 s: 1 worker {one:.2f} runs/s, 2 workers {two:.2f} runs/s; "
            f"parallel efficiency {100 * two / (2 * one):.0f} % (target >= 80 %)"
        )
        for label, recycle, workers in (
            ("one process, no recycling", 0, 1),
            ("one worker recycled every 50 runs", 50, 1),
        ):
            rss: list[int] = []
            started = time.perf_counter()
            sweep(
                DEMO,
                {},
                args.memory_runs,
                out=tmp / f"memory{recycle}",
                workers=workers,
                recycle=recycle,
                stop_time=0.2,
                progress=False,
                on_result=lambda outcome: rss.append(outcome["rss_kb"]),
            )
            wall = time.perf_counter() - started
            head, tail = statistics.median(rss[10:60]), statistics.median(rss[-50:])
            print(
                f"memory over {len(rss)} runs, {label} ({wall:.0f} s): median RSS of runs 10-60 {head / 1024:.1f} MiB, "
                f"of the last 50 {tail / 1024:.1f} MiB, growth {100 * (tail - head) / head:+.1f} % (target within 10 %)"
            )


if __name__ == "__main__":
    main()
