"""A run as a user times it: `python -m flexfmu run SYSTEM --output FILE` in a fresh process, from
the command to the exit, start-up split by phase (as the CLI reports it), alternated between the
systems, medians; then the same with the other core kept busy. The processes run in this
environment without PYTHONDONTWRITEBYTECODE (set on this machine, not on a user's: with it the
master's own modules are compiled from source in every process, about 50 ms).

Targets (issue 17): experiment 1 (5 s) whole process <= 0.7 s, stepping >= 15x real time;
adaptive drop (10 s) whole process <= 1.2 s, stepping >= 30x, also with the other core busy.

Run: python benchmarks/whole_process.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from flexfmu import build_fmus

PROJECT = Path(__file__).resolve().parent.parent
CASES = {  # name: (arguments, simulated seconds, whole-process target s, stepping target x)
    "experiment1": (["systems/paper_b/experiment1.ssd", "--stop-time", "5"], 5.0, 0.7, 15.0),
    "adaptive_drop": (["systems/paper_a/adaptive_drop.ssd", "--stop-time", "10"], 10.0, 1.2, 30.0),
}
PHASES = re.compile(
    r"python and flexfmu start ([0-9.]+) s, load system ([0-9.]+) s, instantiate ([0-9.]+) s, "
    r"initialize ([0-9.]+) s, step ([0-9.]+) s \(([0-9.]+)x real time\), terminate ([0-9.]+) s"
)
NAMES = ("python and flexfmu start", "load system", "instantiate", "initialize", "step", "terminate")


def run_once(arguments: list[str], out: Path) -> dict[str, float]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    started = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "flexfmu", "run", *arguments, "--output", str(out)],
        cwd=PROJECT,
        capture_output=True,
        text=True,
        env=env,
    )
    wall = time.perf_counter() - started
    if done.returncode != 0:
        raise SystemExit(f"flexfmu run {' '.join(arguments)} failed:\n{done.stderr}")
    found = PHASES.search(done.stdout)
    if not found:
        raise SystemExit(f"no phase line in the output of flexfmu run:\n{done.stdout}")
    values = [float(found.group(i)) for i in (1, 2, 3, 4, 5, 7)]
    return {"process": wall, **dict(zip(NAMES, values))}


def measure(repeat: int) -> dict[str, list[dict[str, float]]]:
    runs: dict[str, list[dict[str, float]]] = {name: [] for name in CASES}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeat):
            for name, (arguments, _, _, _) in CASES.items():  # alternated: drift hits both alike
                runs[name].append(run_once(arguments, Path(tmp) / f"{name}.csv"))
    return runs


def machine_speed() -> float:
    """Microseconds per step of the MotorServo model alone, with 4 substeps: how fast this shared
    machine runs plain Python right now (18.6 us on a quiet run of 2026-12-15), to compare runs by.
    (The model's default became 2 substeps; the figure keeps 4 to stay comparable.)"""
    from flexfmu.models import MotorServo

    model = MotorServo()
    model.substeps = 4
    model.initialize(0.0)
    started = time.perf_counter()
    for k in range(5000):
        model.angle_command = 1e-3 * k
        model.step(k * 0.002, 0.002)
    return (time.perf_counter() - started) / 5000 * 1e6


def report(title: str, runs: dict[str, list[dict[str, float]]]) -> None:
    print(f"{title} (machine now: MotorServo model step {machine_speed():.1f} us)")
    for name, (_, simulated, whole_target, step_target) in CASES.items():
        median = {k: statistics.median(r[k] for r in runs[name]) for k in runs[name][0]}
        stepping = simulated / median["step"]
        print(
            f"  {name}: whole process {median['process']:.2f} s (target <= {whole_target:g} s: "
            f"{'met' if median['process'] <= whole_target else 'missed'}), {simulated / median['process']:.1f}x "
            f"real time; stepping {stepping:.1f}x (target >= {step_target:g}x: "
            f"{'met' if stepping >= step_target else 'missed'})"
        )
        print("    " + ", ".join(f"{k} {median[k]:.3f} s" for k in NAMES))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    build_fmus()
    measure(1)  # warm the file cache
    report(f"medians of {args.repeat} cold processes each:", measure(args.repeat))
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        report("the same with the other core busy:", measure(args.repeat))
    finally:
        busy.kill()


if __name__ == "__main__":
    main()
