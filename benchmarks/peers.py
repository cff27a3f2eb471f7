"""flexfmu's whole process against other masters on the same exports, in one run.

For paper B's experiment 1 (5 s at 2 ms) and paper A's adaptive drop (10 s; the other tools at
its base step, 1/300 s), each of these is timed as a whole process, from the command to its exit,
alternated, best of --repeat:

- `python -m flexfmu run SYSTEM.ssd --stop-time T --output f.csv` (the shipped system);
- libcosim: libcosimpy's `CosimExecution.from_ssp_file` on the unzipped `flexfmu export --ssp`
  archive, no observer, `simulate_until(T)`;
- fmpy: `simulate_fmu` of the `flexfmu export --fmu` container (experiment 1 only: the adaptive
  drop's components step at different rates, which one FMU's single step cannot take);
- Ecos (ecospy's `ecos simulate --noParallel`, its CSV of every signal) on the `--ssp` archive.

Each ratio is the tool's time over flexfmu's: above 1, flexfmu is faster. Versions and how to
install the tools: docs/other_tools.md.

Run: python benchmarks/peers.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import shutil
import stat
import subprocess
import sys
import tempfile
import time
import zipfile
from collections.abc import Callable
from pathlib import Path

PROJECT = Path(__file__).resolve().parent.parent
SYSTEMS = {  # name: (shipped system, stop time s, the other tools' step in ns)
    "experiment1": (PROJECT / "systems" / "paper_b" / "experiment1.ssd", 5.0, 2_000_000),
    "adaptive_drop": (PROJECT / "systems" / "paper_a" / "adaptive_drop.ssd", 10.0, 3_333_333),
}
LIBCOSIM = """
import sys
from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
log_output_level(CosimLogLevel.ERROR)
from libcosimpy.CosimExecution import CosimExecution
execution = CosimExecution.from_ssp_file(ssp_path=sys.argv[1], step_size=int(sys.argv[2]))
assert execution.simulate_until(target_time=int(sys.argv[3]))
"""
FMPY = """
import sys
from fmpy import simulate_fmu
simulate_fmu(sys.argv[1], stop_time=float(sys.argv[2]))
"""


def _ecos(folder: Path) -> Path | None:
    """ecospy's `ecos` executable, made executable in a copy (the wheel's file may not be)."""
    try:
        import ecospy
    except ImportError:
        return None
    exe = Path(ecospy.__file__).parent / "binaries" / "ecos"
    copy = folder / "ecos"
    shutil.copy2(exe, copy)
    copy.chmod(copy.stat().st_mode | stat.S_IXUSR)
    return copy


def _wall(argv: list[str], cwd: Path) -> float:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}  # as a user's shell
    started = time.perf_counter()
    done = subprocess.run(argv, cwd=cwd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - started
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed:\n{done.stdout[-2000:]}{done.stderr[-2000:]}")
    return wall


def commands(name: str, folder: Path) -> dict[str, tuple[list[str], Path]]:
    """What each tool runs for system `name`, its exports written into `folder`."""
    from flexfmu.ssp.container_export import export_fmu
    from flexfmu.ssp.export import export_ssp

    system, stop, step_ns = SYSTEMS[name]
    here = folder / name
    here.mkdir()
    ssp = export_ssp(system, here / f"{name}.ssp")
    unzipped = here / "unzipped"
    with zipfile.ZipFile(ssp) as z:
        z.extractall(unzipped)
    runs = {
        "flexfmu run": (
            [sys.executable, "-m", "flexfmu", "run", str(system), "--stop-time", repr(stop), "--output", "f.csv"],
            here,
        ),
        "libcosim": ([sys.executable, "-c", LIBCOSIM, str(unzipped), str(step_ns), str(int(stop * 1e9))], here),
    }
    if name == "experiment1":
        fmu = export_fmu(system, here / f"{name}.fmu")
        runs["fmpy simulate_fmu"] = ([sys.executable, "-c", FMPY, str(fmu), repr(stop)], here)
    ecos = _ecos(folder) if not (folder / "ecos").exists() else folder / "ecos"
    if ecos is not None:
        step = repr(step_ns / 1e9)
        runs["Ecos"] = ([str(ecos), "simulate", "--path", ssp.name, "--stopTime", repr(stop), "--stepSize", step,
                         "--noParallel"], here)  # fmt: skip
    return runs


def measure(runs: dict[str, tuple[list[str], Path]], repeat: int, say: Callable[[str], None]) -> dict[str, float]:
    best = {tool: float("inf") for tool in runs}
    for k in range(repeat):  # alternated: a slow minute of the machine falls on every tool alike
        for tool, (argv, cwd) in runs.items():
            best[tool] = min(best[tool], _wall(argv, cwd))
        say(f"  round {k + 1}/{repeat} done")
    return best


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--system", choices=sorted(SYSTEMS), action="append")
    args = parser.parse_args()
    from flexfmu import build_fmus

    build_fmus()
    with tempfile.TemporaryDirectory(prefix="flexfmu_peers_") as tmp:
        for name in args.system or list(SYSTEMS):
            print(f"{name}: {SYSTEMS[name][1]:g} s simulated, whole processes, best of {args.repeat}", flush=True)
            best = measure(commands(name, Path(tmp)), args.repeat, lambda m: print(m, file=sys.stderr, flush=True))
            ours = best["flexfmu run"]
            print(f"  {'tool':<20} {'wall (s)':>9} {'against flexfmu':>16}")
            for tool, wall in best.items():
                print(f"  {tool:<20} {wall:>9.3f} {wall / ours:>16.2f}")
            slower = [t for t, w in best.items() if t != "flexfmu run" and w < ours]
            print(f"  flexfmu {'at or ahead of every tool' if not slower else 'behind ' + ', '.join(slower)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
