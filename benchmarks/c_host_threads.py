"""Cost per step of our FMUs in a plain C host, on the thread that loaded them and on a worker thread,
and in our own master (Component's reader and stepper, as the algorithm calls them), each step a
doStep and a read of every Real output (the C host also prints them). Target (issue 17): the C host
at least as fast per step as our master.

A C++ master often steps its FMUs on worker threads. The FMU's runtime takes the interpreter's lock
per FMI call with PyGILState_Ensure/Release; on a thread Python does not know, that made and
destroyed a Python thread state per call until the FMU's binary kept one per host thread. The per-step cost is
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

from flexfmu.packaging import builder

PROJECT = Path(__file__).resolve().parents[1]
SHORT, LONG = 1000, 21000


def importer(out: Path) -> Path:
    exe = out / "importer"
    subprocess.run(
        [
            "gcc",
            "-O2",
            f"-I{Path(fmpy.__file__).parent / 'c-code'}",
            "-o",
            str(exe),
            str(PROJECT / "tests" / "c" / "importer.c"),
            "-ldl",
            "-lpthread",
        ],
        check=True,
    )
    return exe


def wall(exe: Path, fmu: Path, steps: int, threaded: bool) -> float:
    md = read_model_description(str(fmu))
    outputs = ",".join(str(v.valueReference) for v in md.modelVariables if v.causality == "output" and v.type == "Real")
    args = [str(exe), extract(str(fmu)), md.coSimulation.modelIdentifier, md.guid, "0.002", str(steps), outputs]
    best = float("inf")
    for _ in range(3):
        started = time.perf_counter()
        subprocess.run(
            args + (["@thread=1"] if threaded else []), check=True, capture_output=True, env={"PATH": "/usr/bin:/bin"}
        )
        best = min(best, time.perf_counter() - started)
    return best


def in_master(fmu: Path, steps: int) -> float:
    """Seconds per step through flexfmu's Component (preallocated FMI buffers), best of 3."""
    from fractions import Fraction

    from flexfmu.importer.fmu_info import FmuInfo
    from flexfmu.importer.system import ComponentSpec
    from flexfmu.master.component import Component

    info = FmuInfo.read(fmu)
    best = float("inf")
    for _ in range(3):
        comp = Component(
            ComponentSpec(name="bench", source=fmu, info=info, step=Fraction(1, 500), parameters={}, where="benchmark")
        )
        comp.instantiate(0.0, 1e9)
        comp.exit_initialization()
        read = comp.reader("Real", [info.variables[n].vr for n in info.outputs() if info.variables[n].type == "Real"])
        step = comp.stepper()
        started = time.perf_counter()
        for k in range(steps):
            step(k * 0.002, 0.002)
            read()
        best = min(best, (time.perf_counter() - started) / steps)
        comp.release()
    return best


def main() -> None:
    fmus = {p.stem: p for p in builder.build_fmus(["Sensor", "GravityArm"])}
    with tempfile.TemporaryDirectory() as tmp:
        exe = importer(Path(tmp))
        for name, fmu in fmus.items():
            per_step = {}
            for threaded in (False, True):
                per_step[threaded] = (wall(exe, fmu, LONG, threaded) - wall(exe, fmu, SHORT, threaded)) / (LONG - SHORT)
            master = in_master(fmu, LONG - SHORT)
            print(
                f"{name:<12} C host: main thread {per_step[False] * 1e6:6.1f} us/step, worker thread "
                f"{per_step[True] * 1e6:6.1f} us/step (ratio worker/main {per_step[True] / per_step[False]:.2f}); "
                f"our master {master * 1e6:6.1f} us/step (ratio C worker/master {per_step[True] / master:.2f})"
            )


if __name__ == "__main__":
    main()
