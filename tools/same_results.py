"""Every shipped system's CSV, byte for byte, in this tree and at another revision: a change meant
to leave every result alone (a refactor) shows `identical` for every system in systems/.

Each tree runs with its own code and builds its own FMUs (the other revision in a git worktree,
removed afterwards); the CSVs are those of `flexfmu run SYSTEM --output`. Exit status 0 when every
system is identical, 1 when one differs or runs in one tree only.

    python tools/same_results.py [--against REV] [--stop-time S]
"""

from __future__ import annotations

import argparse
import filecmp
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run_all(tree: Path, out: Path, stop: str | None) -> dict[str, str]:
    """system (relative to systems/) -> 'ran', or why it did not; the CSVs written into `out`."""
    out.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "PYTHONPATH": str(tree)}  # this tree's flexfmu, not the installed one
    outcome = {}
    for ssd in sorted((tree / "systems").rglob("*.ssd")):
        name = str(ssd.relative_to(tree / "systems"))
        csv = out / (name.replace("/", "__") + ".csv")
        command = [sys.executable, "-m", "flexfmu", "run", str(ssd), "--output", str(csv)]
        done = subprocess.run(
            command + (["--stop-time", stop] if stop else []), cwd=tree, env=env, capture_output=True, text=True
        )
        last = (done.stderr.strip().splitlines() or ["no message"])[-1]
        outcome[name] = "ran" if done.returncode == 0 else f"exit {done.returncode}: {last}"
        print(f"  {tree.name}: {name}: {outcome[name]}", flush=True)
    return outcome


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--against", default="HEAD", help="the revision to compare with (default HEAD: uncommitted changes)"
    )
    parser.add_argument("--stop-time", help="stop every system here (default: each one's own)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="flexfmu_same_") as folder:
        other = Path(folder) / "other"
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(other), args.against], check=True
        )
        try:
            print(f"running every system at {args.against} and in {ROOT}")
            theirs = run_all(other, Path(folder) / "csv_other", args.stop_time)
            ours = run_all(ROOT, Path(folder) / "csv_this", args.stop_time)
            differ = 0
            for name in sorted(set(ours) | set(theirs)):
                a, b = ours.get(name, "absent"), theirs.get(name, "absent")
                if a == b == "ran":
                    csv = name.replace("/", "__") + ".csv"
                    same = filecmp.cmp(Path(folder) / "csv_this" / csv, Path(folder) / "csv_other" / csv, shallow=False)
                    verdict = "identical" if same else "DIFFERENT"
                else:
                    same, verdict = a == b, f"here {a}; at {args.against} {b}"
                differ += not same
                print(f"{name:45s} {verdict}")
            print(f"{len(set(ours) | set(theirs)) - differ} identical, {differ} not")
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(other)], check=False)
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
