"""The CI run with the other core busy: a fresh clone of this checkout's HEAD, `.ci/run` in it
(install from nothing, lint, types, the whole test suite) while a second process spins a core,
repeated; each run's exit status and wall time printed. A suite that fails by chance on a busy
machine is a defect: every run must pass.

    python benchmarks/busy_suite.py [--runs 3] [--keep]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPIN = "while True: pass"


def one_run(k: int, folder: Path) -> tuple[int, float, str]:
    clone = folder / f"clone{k}"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
    spinner = subprocess.Popen([sys.executable, "-c", SPIN])
    started = time.perf_counter()
    try:
        done = subprocess.run(["bash", ".ci/run"], cwd=clone, capture_output=True, text=True)
    finally:
        spinner.kill()
        spinner.wait()
    wall = time.perf_counter() - started
    (folder / f"run{k}.log").write_text(done.stdout + done.stderr)
    summary = next((line for line in reversed(done.stdout.splitlines()) if " in " in line and "passed" in line), "")
    return done.returncode, wall, summary.strip("= ")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--keep", action="store_true", help="keep the clones and logs (their folder is printed)")
    args = parser.parse_args()
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout
    print(f".ci/run on clones of {head.strip()}, the other core spinning, {args.runs} times", flush=True)
    folder = Path(tempfile.mkdtemp(prefix="busy_suite_"))
    failed = 0
    for k in range(1, args.runs + 1):
        code, wall, summary = one_run(k, folder)
        failed += code != 0
        print(f"run {k}: exit {code} in {wall / 60:.1f} min; {summary}", flush=True)
    print(f"{args.runs - failed} of {args.runs} passed" + (f"; logs in {folder}" if args.keep or failed else ""))
    if not (args.keep or failed):
        subprocess.run(["rm", "-rf", str(folder)], check=False)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
