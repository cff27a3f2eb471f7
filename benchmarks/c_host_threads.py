"""Cost per step of our FMUs in a plain C host, on the thread that loaded them and on a worker thread.

A C++ master often steps its FMUs on worker threads. pythonfmu takes the interpreter's lock per
FMI call with PyGILState_Ensure/Release; on a thread Python does not know, that made and destroyed
a Python thread state per call until the loader shim kept one per host thread. The per-step cost is
the difference of a long and a short run (start-up cancels), best of 3.

    python benchmarks/c_host_threads.py
"""
from __future__ import annotations

import subprocess
import tempfile
import time
from pathlib import Path

import fmpy
from fmpy import extract, read_model_description

from flexfmu.build import builder

PROJECT = Path(__file__).resolve().parents[1]
SHORT, LONG = 1000, 21000


def importer(out: Path) -> Path:
    exe = out / "importer"
    subprocess.run(["gcc", "-O2", f"-I{Path(fmpy.__file__).parent / 'c-code'}", "-o", str(exe),
                    str(PROJECT / "tests" / "c" / "importer.c"), "-ldl", "-lpthread"], check=True)
    return exe


def wall(exe: Path, fmu: Path, steps: int, threaded: bool) -> float:
    md = read_model_description(str(fmu))
    outputs = ",".join(str(v.valueReference) for v in md.modelVariables if v.causality == "output" and v.type == "Real")
    args = [str(exe), extract(str(fmu)), md.coSimulation.modelIdentifier, md.guid, "0.002", str(steps), outputs]
    best = float("inf")
    for _ in range(3):
        started = time.perf_counter()
        subprocess.run(args + (["@thread=1"] if threaded else []), check=True, capture_output=True,
                       env={"PATH": "/usr/bin:/bin"})
        best = min(best, time.perf_counter() - started)
    return best


def main() -> None:
    fmus = {p.stem: p for p in builder.build_fmus(["Sensor", "GravityArm"])}
    with tempfile.TemporaryDirectory() as tmp:
        exe = importer(Path(tmp))
        for name, fmu in fmus.items():
            per_step = {}
            for threaded in (False, True):
                per_step[threaded] = (wall(exe, fmu, LONG, threaded) - wall(exe, fmu, SHORT, threaded)) / (LONG - SHORT)
            print(f"{name:<12} main thread {per_step[False] * 1e6:6.1f} us/step   worker thread "
                  f"{per_step[True] * 1e6:6.1f} us/step   ratio worker/main {per_step[True] / per_step[False]:.2f}")


if __name__ == "__main__":
    main()
