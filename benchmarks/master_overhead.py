"""Master overhead: time per component per tick of `flexfmu.run_system` against a hand-written loop
that calls the same FMUs through fmpy directly (target: at most 1.3 times the loop).

The system is a Scenario feeding two Sensors in a feedthrough chain, all at 1 kHz. Both sides do
the same FMI calls per tick (get, set, get, step); the master also records every output.
Run: python benchmarks/master_overhead.py [--stop-time 8] [--repeat 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from _timing import best_wall
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from flexfmu import build_fmus, run_system
from flexfmu.ssp import ssd_writer as ssd

TABLE = "0 0; 10 10"


def hand_written(fmus: dict[str, Path], stop: float, step: float) -> float:
    slaves = {}
    for name, fmu in (("ramp", fmus["Scenario"]), ("first", fmus["Sensor"]), ("second", fmus["Sensor"])):
        md = read_model_description(str(fmu))
        s = FMU2Slave(
            guid=md.guid,
            unzipDirectory=extract(str(fmu)),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        vrs = {v.name: v.valueReference for v in md.modelVariables}
        slaves[name] = (s, vrs)
    ramp, rv = slaves["ramp"]
    first, fv = slaves["first"]
    second, sv = slaves["second"]
    ramp.setString([rv["table"]], [TABLE])
    ramp.setString([rv["interpolation"]], ["linear"])
    for s, _ in slaves.values():
        s.exitInitializationMode()
    out_r = [rv["signal_1"], rv["signal_2"], rv["signal_3"], rv["signal_4"]]
    in_f, out_f = [fv["true_value"]], [fv["measured_value"]]
    in_s, out_s = [sv["true_value"]], [sv["measured_value"]]
    n = round(stop / step)
    rows = []
    started = time.perf_counter()
    for k in range(n):
        t = k * step
        r = ramp.getReal(out_r)
        first.setReal(in_f, [r[0]])
        f = first.getReal(out_f)
        second.setReal(in_s, [f[0]])
        s2 = second.getReal(out_s)
        rows.append((t, *r, f[0], s2[0]))
        ramp.doStep(t, step)
        first.doStep(t, step)
        second.doStep(t, step)
    elapsed = time.perf_counter() - started
    for s, _ in slaves.values():
        s.terminate()
        s.freeInstance()
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--stop-time", type=float, default=8.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    fmus = {p.stem: p for p in build_fmus()}
    step = 0.001
    with tempfile.TemporaryDirectory() as tmp:
        path = ssd.write(
            Path(tmp) / "chain.ssd",
            [
                ssd.component("ramp", fmus["Scenario"], str(step), table=TABLE, interpolation="linear"),
                ssd.component("first", fmus["Sensor"], str(step)),
                ssd.component("second", fmus["Sensor"], str(step)),
            ],
            ["ramp.signal_1->first.true_value", "first.measured_value->second.true_value"],
            stop=args.stop_time,
        )
        run_system(path, stop_time=0.1)  # warm-up: imports, FMU extraction
        loop = min(hand_written(fmus, args.stop_time, step) for _ in range(args.repeat))
        full = best_wall(lambda: run_system(path, stop_time=args.stop_time), args.repeat)
        setup = best_wall(lambda: run_system(path, stop_time=step), args.repeat)  # parse, check, instantiate, one tick
    per = 3 * round(args.stop_time / step)
    stepping = full - setup
    print(f"component-ticks per run: {per}")
    print(f"hand-written fmpy loop:          {loop:.3f} s  ({1e6 * loop / per:.1f} us per component per tick)")
    print(f"flexfmu master, whole run:       {full:.3f} s  ({1e6 * full / per:.1f} us per component per tick)")
    print(f"  of which set-up (parse, check, instantiate): {setup:.3f} s")
    print(f"  stepping and recording:        {stepping:.3f} s  ({1e6 * stepping / per:.1f} us per component per tick)")
    print(f"ratio master / hand-written, stepping: {stepping / loop:.2f}; whole run: {full / loop:.2f} (target <= 1.3)")


if __name__ == "__main__":
    main()
