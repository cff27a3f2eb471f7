"""Model Exchange in our master against fmpy's own `simulate_fmu`, in one run: the Reference FMUs
VanDerPol and BouncingBall (FMI 2.0 and 3.0), 10 s each with CVode at the same relative tolerance
and output interval, best wall time of --repeat runs in this process; and paper B's experiment 1
with its arm as Model Exchange against the same system all co-simulation.

Our figure is `execute` of a loaded one-component system (instantiation, initialization and the
run; loading the .ssd is left out, as fmpy reads the description before its clock starts too);
fmpy's, `simulate_fmu(fmi_type="ModelExchange", solver="CVode")` with the description read once.

Run: FLEXFMU_REFERENCE_FMUS=... FLEXFMU_REFERENCE_FMUS2=... python benchmarks/model_exchange_speed.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from _timing import best_wall
from fmpy import read_model_description, simulate_fmu

from flexfmu import load_system
from flexfmu.master.run import execute
from flexfmu.project import SYSTEMS

STOP, INTERVAL, TOLERANCE = 10.0, 0.01, 1e-6
FOLDERS = {"2.0": "FLEXFMU_REFERENCE_FMUS2", "3.0": "FLEXFMU_REFERENCE_FMUS"}


def system_of(fmu: Path, folder: Path) -> Path:
    """A system of the one FMU as a Model Exchange component, stepping at INTERVAL."""
    notes = (
        f'<fx:Stepping stepSize="{INTERVAL}"/>',
        f'<fx:Solver interface="ModelExchange" relativeTolerance="{TOLERANCE}"/>',
    )
    annotations = "".join(f'<ssc:Annotation type="org.flexfmu">{n}</ssc:Annotation>' for n in notes)
    ssd = folder / f"{fmu.stem}.ssd"
    ssd.write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
        'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:fx="https://flexfmu.org/ssp/1" '
        f'version="1.0" name="{fmu.stem}"><ssd:System name="{fmu.stem}"><ssd:Elements>'
        f'<ssd:Component name="m" source="{fmu}"><ssd:Annotations>{annotations}</ssd:Annotations></ssd:Component>'
        f'</ssd:Elements></ssd:System><ssd:DefaultExperiment startTime="0" stopTime="{STOP}"/>'
        "</ssd:SystemStructureDescription>\n"
    )
    return ssd


def reference_fmus(repeat: int) -> None:
    print(f"{'FMU':<24} {'ours (s)':>9} {'fmpy (s)':>9} {'ours/fmpy':>10}")
    with tempfile.TemporaryDirectory() as tmp:
        for version, variable in FOLDERS.items():
            folder = os.environ.get(variable)
            if not folder:
                print(f"FMI {version}: set {variable} to a folder of the Reference FMUs (docs/other_tools.md)")
                continue
            for name in ("VanDerPol", "BouncingBall"):
                fmu = Path(folder) / f"{name}.fmu"
                desc = load_system(system_of(fmu, Path(tmp)))
                md = read_model_description(str(fmu))
                ours = best_wall(lambda: execute(desc), repeat)
                theirs = best_wall(
                    lambda: simulate_fmu(
                        str(fmu),
                        model_description=md,
                        fmi_type="ModelExchange",
                        solver="CVode",
                        stop_time=STOP,
                        output_interval=INTERVAL,
                        relative_tolerance=TOLERANCE,
                        record_events=False,
                    ),  # fmt: skip
                    repeat,
                )
                print(f"{name + ' FMI ' + version:<24} {ours:>9.3f} {theirs:>9.3f} {ours / theirs:>10.2f}")


def experiment1(repeat: int) -> None:
    walls = {}
    for name in ("experiment1", "experiment1_model_exchange"):
        desc = load_system(SYSTEMS / "paper_b" / f"{name}.ssd")
        walls[name] = best_wall(lambda: execute(desc), repeat)
    cs, me = walls["experiment1"], walls["experiment1_model_exchange"]
    print(
        f"paper B experiment 1, 5 s: all co-simulation {cs:.3f} s, the arm as Model Exchange {me:.3f} s ({me / cs:.2f}x)"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    reference_fmus(args.repeat)
    experiment1(args.repeat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
