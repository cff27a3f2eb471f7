"""A long run: paper A's adaptive drop for an hour simulated with `flexfmu run --output`, each run
in a fresh process as a user starts it.

1. Peak RSS of the 60 s run and of the 3600 s run (target: within 10 MB of each other).
2. The same seed in two halves: `--stop-time 1800 --save-state`, then `--resume` to 3600 s. The
   second half's rows against the whole run's rows from 1800 s on (target: identical, byte for
   byte in the CSV).

    python benchmarks/long_run.py [--long 3600] [--seed 1]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SYSTEM = Path(__file__).resolve().parents[1] / "systems" / "paper_a" / "adaptive_drop.ssd"
CLI = """
import resource, sys
from flexfmu.cli import main
code = main(["run", *sys.argv[1:]])
print("peak", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, code)
"""


def run(*args: str) -> tuple[float, float]:
    """(peak RSS in MB, wall seconds) of one `flexfmu run` process."""
    started = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", CLI, str(SYSTEM), *args], capture_output=True, text=True)
    wall = time.perf_counter() - started
    last = done.stdout.strip().splitlines()[-1].split() if done.stdout.strip() else []
    if done.returncode != 0 or not last or last[0] != "peak" or last[2] != "0":
        sys.exit(f"flexfmu run {' '.join(args)} failed:\n{done.stdout}\n{done.stderr}")
    return float(last[1]), wall


def rows_from(csv: Path, time_from: float) -> list[str]:
    lines = csv.read_text().splitlines()
    return [line for line in lines[1:] if not line.startswith("#") and float(line.split(",", 1)[0]) >= time_from]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--long", type=float, default=3600.0, help="simulated seconds of the long run")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    half = args.long / 2
    seed = ["--seed", str(args.seed)]
    with tempfile.TemporaryDirectory(prefix="long_run_") as tmp:
        folder = Path(tmp)
        short_rss, short_wall = run("--stop-time", "60", "--output", str(folder / "short.csv"), *seed)
        print(f"60 s simulated: peak RSS {short_rss:.1f} MB ({short_wall:.1f} s wall)")
        long_rss, long_wall = run("--stop-time", str(args.long), "--output", str(folder / "whole.csv"), *seed)
        print(f"{args.long:g} s simulated: peak RSS {long_rss:.1f} MB ({long_wall:.1f} s wall)")
        print(f"  growth {long_rss - short_rss:+.1f} MB (target within 10 MB)")
        state = folder / "middle.state"
        run("--stop-time", str(half), "--output", str(folder / "first.csv"), "--save-state", str(state), *seed)
        _, resume_wall = run(
            "--stop-time", str(args.long), "--output", str(folder / "second.csv"), "--resume", str(state), *seed
        )
        whole, second = rows_from(folder / "whole.csv", half), rows_from(folder / "second.csv", half)
        same = whole == second
        print(
            f"two halves, the state saved at {half:g} s ({state.stat().st_size / 1024:.0f} kB) and resumed "
            f"({resume_wall:.1f} s wall): {len(second)} rows from {half:g} s, "
            + ("identical to the whole run's, byte for byte" if same else "NOT identical to the whole run's")
        )
        if not same:
            first_bad = next(i for i, (a, b) in enumerate(zip(whole, second)) if a != b) if whole and second else 0
            print(
                f"  first difference at row {first_bad}: {whole[first_bad : first_bad + 1]} / {second[first_bad : first_bad + 1]}"
            )


if __name__ == "__main__":
    main()
