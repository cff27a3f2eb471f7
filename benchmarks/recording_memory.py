"""Memory of a run as it gets longer: peak RSS of paper B experiment 1 for 10 s and 60 s simulated,
each in a fresh process, kept in memory (the Python API) and written to CSV as well; the growth per
simulated second is what recording costs, printed beside 8 bytes per recorded value. Then
`flexfmu run --output` (rows to the file only) for 10 s and `--long` s (600 by default): target
flat, within 5 %.

    python benchmarks/recording_memory.py [--long 600]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

SYSTEM = Path(__file__).resolve().parents[1] / "systems" / "paper_b" / "experiment1.ssd"
PROBE = """
import resource, sys
from flexfmu import run_system
r = run_system(sys.argv[1], stop_time=float(sys.argv[2]), csv=sys.argv[3] if len(sys.argv) > 3 else None)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, len(r.time), len(r.signals))
"""


def peak_mb(stop: float, csv: Path | None) -> tuple[float, int, int]:
    args = [sys.executable, "-c", PROBE, str(SYSTEM), str(stop)] + ([str(csv)] if csv else [])
    rss, rows, signals = subprocess.run(args, check=True, capture_output=True, text=True).stdout.split()
    return float(rss), int(rows), int(signals)


CLI = """
import resource, sys
from flexfmu.cli import main
code = main(["run", sys.argv[1], "--stop-time", sys.argv[2], "--output", sys.argv[3]])
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, code)
"""


def cli_peak_mb(stop: float, csv: Path) -> float:
    out = subprocess.run(
        [sys.executable, "-c", CLI, str(SYSTEM), str(stop), str(csv)], check=True, capture_output=True, text=True
    ).stdout.split()
    if out[-1] != "0":
        raise SystemExit(f"flexfmu run failed: {out}")
    return float(out[-2])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--long", type=float, default=600.0, help="simulated seconds of the long CLI run")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for label, csv in (("in memory", None), ("and to CSV", Path(tmp) / "e1.csv")):
            (short, rows_s, n), (long, rows_l, _) = peak_mb(10.0, csv), peak_mb(60.0, csv)
            per_second = (long - short) / 50.0
            ideal = (rows_l - rows_s) / 50.0 * (n + 1) * 8 / 2**20
            print(
                f"{label:<11} peak RSS 10 s: {short:6.1f} MB, 60 s: {long:6.1f} MB; growth {per_second:.3f} MB per "
                f"simulated s ({ideal:.3f} MB/s is 8 bytes per value)"
            )
        csv = Path(tmp) / "cli.csv"
        short, long = cli_peak_mb(10.0, csv), cli_peak_mb(args.long, csv)
        print(
            f"flexfmu run --output: peak RSS 10 s: {short:6.1f} MB, {args.long:g} s: {long:6.1f} MB "
            f"({100 * (long / short - 1):+.1f} %; target within ±5 %), CSV {csv.stat().st_size / 2**20:.0f} MB"
        )


if __name__ == "__main__":
    main()
