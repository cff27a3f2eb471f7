"""Where the stepping time of a system goes: the same FixedStepAlgorithm over the same components,
once through FMI (our FMUs, as `flexfmu run` steps them, without the observers) and once over the
plain Python models in this process (no FMI at all), with the models' own step and output
updates timed inside. The three figures, in one run, split a tick into the models' code, the
master's Python and the FMI crossing (ctypes, our runtime and the ModelSlave).

Issue 17's stepping targets (experiment 1 >= 15x real time, adaptive drop >= 30x) are set against
the first line: a target beyond "no FMI at all" cannot be met by the master.

With --fmi 3 the FMUs are the FMI 3.0 builds (flexfmu build --fmi 3): the same systems, each
component's source pointed at build/fmi3_fmus. With --baseline DIR, the same systems over the FMUs
in DIR are stepped too, in the same run (docs/benchmarks.md says how to build an older version's).

Run: python benchmarks/stepping_floor.py [--repeat 3] [--fmi 3] [--baseline DIR]
"""

from __future__ import annotations

import argparse
import operator
import shutil
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from flexfmu import build_fmus, models
from flexfmu.api import build_and_load
from flexfmu.importer.system import ComponentSpec, SystemDescription
from flexfmu.master.algorithm import FixedStepAlgorithm
from flexfmu.master.component3 import EVENT_MODE_CLAUSE
from flexfmu.master.components import fmu_component
from flexfmu.packaging import builder

PROJECT = Path(__file__).resolve().parent.parent
CASES = {
    "experiment1": ("systems/paper_b/experiment1.ssd", 5.0),
    "adaptive_drop": ("systems/paper_a/adaptive_drop.ssd", 10.0),
}


class InProcess:
    """A component of the system as its plain model object, with the calls the algorithm makes
    (reader, writer, stepper) and the ModelSlave's rule for outputs: refreshed from the inputs
    before they are read. `model_seconds` sums the time spent in the model's own code."""

    def __init__(self, spec: ComponentSpec, start_time: float):
        self.name, self.time = spec.name, start_time
        self.model = getattr(models, spec.info.model_identifier)()
        self._name_of = {v.vr: name for name, v in spec.info.variables.items()}
        self._types = {name: v.type for name, v in spec.info.variables.items()}
        for name, value in spec.parameters.items():
            setattr(self.model, name, value)
        self._feedthrough = any(v.depends_on for v in type(self.model).variables)
        self._initializing, self._stale, self.model_seconds = True, True, 0.0

    def _refresh(self) -> None:
        if self._stale:
            started = time.perf_counter()
            if self._initializing:
                self.model.initialize(self.time)
            elif self._feedthrough:
                self.model.update_outputs(self.time)
            self.model_seconds += time.perf_counter() - started
            self._stale = False

    def reader(self, type_name: str, vrs: Sequence[int]) -> Callable[[], list[Any]]:
        names = [self._name_of[vr] for vr in vrs]
        get = operator.attrgetter(*names)

        def read() -> list[Any]:
            self._refresh()
            got = get(self.model)
            return [got] if len(names) == 1 else list(got)

        return read

    def writer(self, type_name: str, vrs: Sequence[int]) -> Callable[[Sequence[Any]], None]:
        names = [self._name_of[vr] for vr in vrs]

        def write(values: Sequence[Any]) -> None:
            for name, value in zip(names, values):
                setattr(self.model, name, value)
            self._stale = True

        return write

    def stepper(self) -> Callable[[float, float], None]:
        def do_step(t: float, h: float) -> None:
            self.time = t
            self._refresh()
            started = time.perf_counter()
            self.model.step(t, h)
            self.model_seconds += time.perf_counter() - started
            self.time, self._stale = t + h, True

        return do_step

    def exit_initialization(self) -> None:
        self.model.initialize(self.time)
        self._initializing, self._stale, self.model_seconds = False, False, 0.0  # stepping only

    def failure(self, error: Exception, call: str = "") -> Exception:
        return error


def stepping_seconds(desc: SystemDescription, components: dict[str, Any]) -> float:
    algorithm = FixedStepAlgorithm(desc, components)
    algorithm.initialize()
    started = time.perf_counter()
    for n in range(algorithm.n_end):
        algorithm.do_step(n)
    return time.perf_counter() - started


def through_fmi(desc: SystemDescription) -> float:
    components = {name: fmu_component(spec) for name, spec in desc.components.items()}
    try:
        for name, comp in components.items():
            comp.instantiate(desc.start_time, desc.stop_time)
            comp.set_values(desc.components[name].parameters)
        return stepping_seconds(desc, components)
    finally:
        for comp in components.values():
            comp.release()


def in_process(desc: SystemDescription) -> tuple[float, float]:
    components = {name: InProcess(spec, desc.start_time) for name, spec in desc.components.items()}
    wall = stepping_seconds(desc, components)
    return wall, sum(c.model_seconds for c in components.values())


def copy_with_fmus(system: Path, folder: Path, fmus: Path) -> Path:
    """A copy of `system` (with its folder's parameter files) whose FMUs are those in `fmus`."""
    target = folder / fmus.name / system.parent.name
    shutil.copytree(system.parent, target, dirs_exist_ok=True)
    copy = target / system.name
    copy.write_text(system.read_text().replace('source="../../build/fmus/', f'source="{fmus}/'))
    return copy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="the FMUs' FMI version (default 2)")
    parser.add_argument(
        "--baseline",
        type=Path,
        metavar="DIR",
        help="a folder of the same FMUs built another way (e.g. by flexfmu at ea3bdaa, through pythonfmu's "
        "binary), stepped beside ours in the same run",
    )
    args = parser.parse_args()
    build_fmus()
    if args.fmi == 3:
        build_fmus(fmi=3)
    folder = Path(tempfile.mkdtemp(prefix="stepping_floor_"))
    if args.fmi == 3:
        print(
            "FMI 3.0: a sampled component's FMU has a clock, so it is instantiated with event mode\n"
            f"  ({EVENT_MODE_CLAUSE}),\n"
            "  and enters Event Mode at its ticks only (fmi3EnterEventMode, fmi3SetClock, fmi3UpdateDiscreteStates,\n"
            "  fmi3EnterStepMode); our runtime keeps the modes in C, and a tick calls into the model's Python twice."
        )
    for name, (path, simulated) in CASES.items():
        system = PROJECT / path if args.fmi == 2 else copy_with_fmus(PROJECT / path, folder, builder.FMI3_OUT)
        desc = build_and_load(system, stop_time=simulated)
        baseline = None
        if args.baseline:
            baseline = build_and_load(
                copy_with_fmus(PROJECT / path, folder, args.baseline.resolve()), stop_time=simulated
            )
        fmi, plain, model, old = [], [], [], []
        for _ in range(args.repeat):  # alternated, so that the machine's drift hits all alike
            fmi.append(through_fmi(desc))
            wall, inside = in_process(desc)
            plain.append(wall)
            model.append(inside)
            if baseline is not None:
                old.append(through_fmi(baseline))
        f, p, m = min(fmi), min(plain), min(model)
        ticks = round(simulated / float(desc.base_step))
        print(
            f"{name} ({simulated:g} s simulated, {ticks} base ticks, {len(desc.components)} FMI {args.fmi}.0 components), "
            f"stepping only, best of {args.repeat}:"
        )
        print(
            f"  the models' own code alone:            {m:.3f} s ({simulated / m:5.1f}x real time), "
            f"{1e6 * m / ticks:6.1f} us per tick"
        )
        print(
            f"  + the master, no FMI (plain models):   {p:.3f} s ({simulated / p:5.1f}x real time), "
            f"{1e6 * (p - m) / ticks:6.1f} us per tick of master"
        )
        print(
            f"  + FMI (our FMUs, as flexfmu run does): {f:.3f} s ({simulated / f:5.1f}x real time), "
            f"{1e6 * (f - p) / ticks:6.1f} us per tick of FMI crossing"
        )
        if old:
            b = min(old)
            print(
                f"  + FMI (the baseline's FMUs):           {b:.3f} s ({simulated / b:5.1f}x real time), "
                f"{1e6 * (b - p) / ticks:6.1f} us per tick of FMI crossing"
            )


if __name__ == "__main__":
    main()
