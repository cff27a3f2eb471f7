"""What an FMI call costs through our runtimes, FMI 2.0 and FMI 3.0, and an older build, in one run.

The same FMU definition built twice: FMI 2.0 (ctypes -> flexfmu/packaging/runtime2.c -> slave) and
FMI 3.0 (ctypes -> runtime3.c -> slave), and with --baseline a third FMI 2.0 build made another way
(flexfmu's builds up to ea3bdaa: ctypes -> loader shim -> pythonfmu's C++ -> slave), all driven by
fmpy's FMU2Slave / FMU3Slave in this process, so that all pay the same ctypes crossing.
Per call, through the raw ctypes functions with buffers made once (as flexfmu's master calls them):
a get of one output, a set of one input, a step. For a sampled model's FMU (--fmu TipController),
also an FMI 3.0 step stepped by its sample period in event mode, as our master makes it: the step,
fmi3EnterEventMode, fmi3SetClock, fmi3UpdateDiscreteStates and fmi3EnterStepMode, against the FMI
2.0 build's plain step by the same period. Then the instantiation of a further instance
(loading the library and fmiXInstantiate; the first of the process starts the model's imports and
is left out), and the RSS this process keeps per instance made, freed and unloaded from a fresh
extraction of the FMU.

Run: python benchmarks/fmi3_calls.py [--fmu Sensor] [--calls 20000] [--repeat 3] [--baseline OLD.fmu]
                                    [--control OTHER.fmu] [--loads 400]
"""

from __future__ import annotations

import argparse
import ctypes
import resource
import tempfile
import time
from collections.abc import Callable
from typing import Any

from _timing import best_wall
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from flexfmu.packaging import builder


def rss_mib() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def make(fmi: int, path: str, folder: str) -> tuple[Any, Any]:
    md = read_model_description(path)
    kind = FMU3Slave if fmi == 3 else FMU2Slave
    slave = kind(
        guid=md.guid,
        unzipDirectory=extract(path, folder),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="bench",
    )
    slave.instantiate()
    if fmi == 3:
        slave.enterInitializationMode(startTime=0.0)
    else:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
    slave.exitInitializationMode()
    return slave, md


def calls(fmi: int, slave: Any, md: Any) -> dict[str, Callable[[], Any]]:
    """One output read, one input written, one step: the raw ctypes functions with buffers made once,
    as flexfmu's master calls them (fmpy's getReal & co. would add their own allocations)."""
    out = next(v.valueReference for v in md.modelVariables if v.causality == "output")
    inp = next(v.valueReference for v in md.modelVariables if v.causality == "input")
    f, c = slave._functions, slave.component
    vr_out, vr_in = (ctypes.c_uint32 * 1)(out), (ctypes.c_uint32 * 1)(inp)
    y, u = (ctypes.c_double * 1)(), (ctypes.c_double * 1)(0.5)
    clock = {"t": 0.0}
    if fmi == 3:
        get, put, do = f["fmi3GetFloat64"], f["fmi3SetFloat64"], f["fmi3DoStep"]
        flags = [ctypes.c_bool() for _ in range(3)]
        last = ctypes.c_double()
        refs = [ctypes.byref(x) for x in (*flags, last)]

        def step() -> None:
            do(c, clock["t"], 0.002, True, *refs)
            clock["t"] += 0.002

        return {
            "get one output": lambda: get(c, vr_out, 1, y, 1),
            "set one input": lambda: put(c, vr_in, 1, u, 1),
            "step": step,
        }
    get, put, do = f["fmi2GetReal"], f["fmi2SetReal"], f["fmi2DoStep"]

    def step2() -> None:
        do(c, clock["t"], 0.002, 1)
        clock["t"] += 0.002

    return {"get one output": lambda: get(c, vr_out, 1, y), "set one input": lambda: put(c, vr_in, 1, u), "step": step2}


def per_call(fmi: int, path: str, n: int, repeat: int) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as folder:
        slave, md = make(fmi, path, folder)
        figures = {}
        for name, fn in calls(fmi, slave, md).items():

            def loop(fn: Callable[[], Any] = fn) -> None:
                for _ in range(n):
                    fn()

            figures[name] = best_wall(loop, repeat) / n * 1e6
        slave.terminate()
        slave.freeInstance()
    return figures


def ticked_step(path: str, n: int, repeat: int) -> tuple[float, float]:
    """(the sample period; microseconds per FMI 3.0 step with its tick, in event mode)."""
    with tempfile.TemporaryDirectory() as folder:
        md = read_model_description(path)
        slave = FMU3Slave(
            guid=md.guid,
            unzipDirectory=extract(path, folder),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="bench",
        )
        slave.instantiate(eventModeUsed=True)
        slave.enterInitializationMode(startTime=0.0)
        slave.exitInitializationMode()  # in Event Mode, at the first tick
        (clock,) = [v.valueReference for v in md.modelVariables if v.type == "Clock"]
        f, c = slave._functions, slave.component
        vr, on = (ctypes.c_uint32 * 1)(clock), (ctypes.c_bool * 1)(True)
        interval, qualifier = (ctypes.c_double * 1)(), (ctypes.c_int * 1)()
        f["fmi3GetIntervalDecimal"](c, vr, 1, interval, qualifier)
        h, t = interval[0], [0.0]
        flags = [ctypes.c_bool() for _ in range(5)]
        next_time, last = ctypes.c_double(), ctypes.c_double()
        update_refs = [ctypes.byref(x) for x in (*flags, next_time)]
        step_refs = [ctypes.byref(x) for x in (*flags[:3], last)]
        enter_event, set_clock, update = f["fmi3EnterEventMode"], f["fmi3SetClock"], f["fmi3UpdateDiscreteStates"]
        enter_step, do = f["fmi3EnterStepMode"], f["fmi3DoStep"]

        def tick() -> None:
            set_clock(c, vr, 1, on)
            update(c, *update_refs)
            enter_step(c)

        tick()

        def loop() -> None:
            for _ in range(n):
                do(c, t[0], h, True, *step_refs)
                t[0] += h
                enter_event(c)
                tick()

        per_step = best_wall(loop, repeat) / n * 1e6
        slave.terminate()
        slave.freeInstance()
    return h, per_step


def plain_step2(path: str, h: float, n: int, repeat: int) -> float:
    """Microseconds per FMI 2.0 step of `h`, the raw ctypes function."""
    with tempfile.TemporaryDirectory() as folder:
        slave, _ = make(2, path, folder)
        do, c, t = slave._functions["fmi2DoStep"], slave.component, [0.0]

        def loop() -> None:
            for _ in range(n):
                do(c, t[0], h, 1)
                t[0] += h

        per_step = best_wall(loop, repeat) / n * 1e6
        slave.terminate()
        slave.freeInstance()
    return per_step


def instantiation_and_memory(fmi: int, path: str, loads: int) -> tuple[float, float, float]:
    """(ms per instantiation after the first, the FMU already unzipped; kB of RSS kept per load
    from a fresh folder, instantiated, freed and its library unloaded, over the first half of the
    loads after the second, and over the second half). The importer's own allocations settle
    within a few hundred loads, so that what the second half keeps is what each load leaves."""
    walls, marks = [], {}
    md = read_model_description(path)
    kind = FMU3Slave if fmi == 3 else FMU2Slave
    half = loads // 2
    for k in range(loads):
        with tempfile.TemporaryDirectory() as folder:
            unzipped = extract(path, folder)
            started = time.perf_counter()
            slave = kind(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier)
            slave.instantiate()
            walls.append(time.perf_counter() - started)
            slave.freeInstance()
            slave.freeLibrary()
        if k in (1, half, loads - 1):
            marks[k] = rss_mib()
    first = (marks[half] - marks[1]) * 1024 / max(half - 1, 1)
    second = (marks[loads - 1] - marks[half]) * 1024 / max(loads - 1 - half, 1)
    return 1000 * min(walls[1:]), first, second


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu", default="Sensor", help="an FMU of fmus/ (default Sensor)")
    parser.add_argument("--calls", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--loads", type=int, default=400, help="instances made from fresh folders (at least 8)")
    parser.add_argument(
        "--baseline",
        metavar="FMU",
        help="an FMI 2.0 build of the same definition made another way, timed beside the others "
        "(e.g. built by flexfmu at ea3bdaa, through pythonfmu's binary)",
    )
    parser.add_argument(
        "--control",
        metavar="FMU",
        help="an FMU not built by flexfmu (e.g. a Reference FMU), whose RSS kept per load is measured the "
        "same way: what the importer (fmpy) keeps",
    )
    args = parser.parse_args()
    builds = {f"FMI {fmi}.0": (fmi, str(builder.build_fmus([args.fmu], fmi=fmi)[0])) for fmi in (2, 3)}
    if args.baseline:
        builds = {"baseline": (2, args.baseline), **builds}
    labels = list(builds)
    print(f"{args.fmu}: microseconds per call (best of {args.repeat} x {args.calls}), this process, ctypes")
    for label, (_, path) in builds.items():
        print(f"  {label}: {path}")
    results = {label: per_call(fmi, path, args.calls, args.repeat) for label, (fmi, path) in builds.items()}
    first, others = labels[0], labels[1:]
    ratio_heads = "".join(f"{label + ' / ' + first:>20}" for label in others)
    print(f"{'call':<16}" + "".join(f"{label:>10}" for label in labels) + ratio_heads)
    for name in results[first]:
        row = "".join(f"{results[label][name]:>10.2f}" for label in labels)
        ratios = "".join(f"{results[label][name] / results[first][name]:>20.2f}" for label in others)
        print(f"{name:<16}{row}{ratios}")
    fmi3_path = builds["FMI 3.0"][1]
    if read_model_description(fmi3_path).coSimulation.hasEventMode:
        h, ticked = ticked_step(fmi3_path, args.calls, args.repeat)
        plain = plain_step2(builds["FMI 2.0"][1], h, args.calls, args.repeat)
        print(f"a step of its sample period {h:.6g} s: FMI 2.0 {plain:.2f} us, FMI 3.0 with its tick in event mode")
        print(f"  (step, enter Event Mode, set clock, update, enter Step Mode) {ticked:.2f} us: {ticked / plain:.2f} x")
    if args.control:
        fmi = 3 if read_model_description(args.control).fmiVersion.startswith("3") else 2
        builds[f"control (FMI {fmi}.0)"] = (fmi, args.control)
    print(f"instantiation after the first; RSS kept per load over {args.loads} loads from fresh folders, in halves:")
    for label, (fmi, path) in builds.items():
        ms, first, second = instantiation_and_memory(fmi, path, max(args.loads, 8))
        print(f"  {label}: {ms:.1f} ms; {first:.2f} kB, then {second:.2f} kB")


if __name__ == "__main__":
    main()
