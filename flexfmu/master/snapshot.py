"""A run's state at its stop time, saved to a file, and a later run that goes on from it
(`flexfmu run --save-state FILE`, `--resume FILE`; `run_system(save_state=..., resume=...)`).

The file is a zip archive: `state.json` (the format, the system's name, start time and base step,
the tick and time saved at, every connected value the algorithm holds, each component's FMU
token, parameter values and FMI 3.0 clock position) and `components/<name>.bin`, each FMU's serialized state
(fmi2SerializeFMUstate, fmi3SerializeFMUState). A run resumed from it instantiates and initializes
its components as any run does, then sets each FMU's state and the values, applies no scenario
event at or before the saved time (their effect is in the states), and steps on from the saved
tick: its rows from there are those of one run over the whole time, bit for bit.

The state is saved only where every component has just completed a step (a tick every component
is due at), and only from FMUs that can get and serialize their state: both are checked before
the run, as bad input.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import zipfile
import zlib
from collections.abc import Callable, Mapping
from fractions import Fraction
from pathlib import Path
from typing import Any

from ..importer.errors import InputError, Problem
from ..importer.system import SystemDescription
from .algorithm import AlgorithmState, FixedStepAlgorithm
from .errors import OutputFailure
from .simulator import Simulator

FORMAT = "flexfmu-state-1"
_MANIFEST = "state.json"
MAX_ENTRY_BYTES = 256 * 2**20  # an entry of a state file, uncompressed: read only below this


def check_savable(desc: SystemDescription, path: Path, on_grid: bool, n_end: int, cycle: int) -> None:
    """Raise InputError, before anything runs, if the state at the stop time cannot be saved."""
    where = "--save-state"
    unable = [n for n, s in desc.components.items() if not s.info.can_get_set_state]
    if unable:
        raise InputError(
            Problem(
                str(path),
                where,
                f"component(s) {', '.join(unable)} cannot get and set their FMU state (canGetAndSetFMUstate false)",
                "save the state of systems whose FMUs can, or run the whole time in one go",
            )
        )
    if not on_grid or n_end % cycle:
        rate = float(desc.base_step) * cycle
        raise InputError(
            Problem(
                str(path),
                where,
                f"the stop time {desc.stop_time:g} s falls inside a component's step (every component is "
                f"due together every {rate:g} s)",
                f"give a stop time that is a multiple of {rate:g} s from the start",
            )
        )
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(
            Problem(
                str(path),
                where,
                f"its folder cannot be made: {e.strerror or e}",
                "give a file in a folder you can write",
            )
        ) from None
    if path.is_dir() or not os.access(path.parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise InputError(Problem(str(path), where, "cannot be written", "give a file in a folder you can write"))


def save(
    path: Path, desc: SystemDescription, state: AlgorithmState, time: float, components: Mapping[str, Simulator]
) -> None:
    """Write the state of the run (the algorithm's, at time `time`, and each component's) to `path`,
    through a partial file."""
    n, values = state.tick, list(state.values)
    manifest = {
        "format": FORMAT,
        "system": desc.name,
        "start_time": desc.start_time,
        "base_step": str(desc.base_step),
        "tick": n,
        "time": time,
        "values": values,
        "components": {
            name: {
                "token": desc.components[name].info.guid,
                "parameters": desc.components[name].parameters,
                **comp.clock_position(),
            }
            for name, comp in components.items()
        },
    }
    partial = path.with_name(path.name + ".part")
    try:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr(_MANIFEST, json.dumps(manifest, indent=1))
            for name, comp in components.items():
                z.writestr(f"components/{name}.bin", comp.save_state())
        partial.replace(path)
    except OSError as e:  # a full disk, a folder gone: the run's results stand, a state file before stays
        with contextlib.suppress(OSError):
            partial.unlink(missing_ok=True)
        raise OutputFailure(path, time, e.strerror or str(e)) from None


def _check_fields(manifest: dict[str, Any], bad: Callable[[str, str, str], InputError]) -> None:
    """The manifest's fields, each of its type, and its tick at its time: a hand-edited or damaged
    file is refused naming the field, before anything is restored."""
    fix = "give a file written by flexfmu run --save-state, unedited"
    kinds = {"tick": int, "time": float, "start_time": float, "base_step": str, "system": str, "values": list}
    for key, kind in {**kinds, "components": dict}.items():
        value = manifest.get(key)
        number = kind is float and isinstance(value, int) and not isinstance(value, bool)
        if not (isinstance(value, kind) and not isinstance(value, bool) or number):
            raise bad(f"{_MANIFEST}: {key}", f"{value!r} is no {kind.__name__}", fix)
    if not all(isinstance(e, dict) for e in manifest["components"].values()):
        raise bad(f"{_MANIFEST}: components", "an entry is no object", fix)
    if not all(math.isfinite(manifest[k]) for k in ("time", "start_time")) or manifest["tick"] < 0:
        raise bad(f"{_MANIFEST}: time", f"tick {manifest['tick']} at t = {manifest['time']} s", fix)
    try:
        step = Fraction(manifest["base_step"])
    except (ValueError, ZeroDivisionError):
        raise bad(f"{_MANIFEST}: base_step", f"{manifest['base_step']!r} is no step", fix) from None
    at = manifest["start_time"] + float(manifest["tick"] * step)
    if step <= 0 or not math.isclose(at, manifest["time"], rel_tol=1e-9, abs_tol=1e-9):
        raise bad(
            f"{_MANIFEST}: tick",
            f"tick {manifest['tick']} of {step} s from {manifest['start_time']} s is t = {at:g} s, "
            f"and the file says {manifest['time']} s",
            fix,
        )


class Saved:
    """A state file read and checked against the system it resumes."""

    def __init__(self, path: Path, desc: SystemDescription):
        self.path = Path(path)

        def bad(element: str, problem: str, fix: str) -> InputError:
            return InputError(Problem(str(self.path), element, problem, fix))

        manifest, self.states = self._read(bad)
        if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
            raise bad(_MANIFEST, "not a state file of this format", "save the state again with this flexfmu")
        _check_fields(manifest, bad)
        self.tick, self.time, self.values = manifest["tick"], manifest["time"], manifest["values"]
        self.entries = {name: entry for name, entry in manifest["components"].items()}
        if manifest["system"] != desc.name or set(self.entries) != set(desc.components):
            raise bad(
                "system",
                f"saved from system {manifest['system']!r} with components {', '.join(sorted(self.entries))}; "
                f"this is {desc.name!r} with {', '.join(sorted(desc.components))}",
                "resume the system the state was saved from",
            )
        for name, entry in self.entries.items():
            if entry.get("token") != desc.components[name].info.guid:
                raise bad(
                    f"component {name!r}",
                    "its FMU is not the one the state was saved from (another guid or instantiationToken)",
                    "resume with the FMUs of the saved run, or save the state again",
                )
        for name, entry in self.entries.items():
            given = json.loads(json.dumps(desc.components[name].parameters))  # as the file holds them
            for key in sorted(set(given) | set(entry.get("parameters", {}))):
                then, now = entry.get("parameters", {}).get(key), given.get(key)
                if then != now:
                    raise bad(
                        f"component {name!r}",
                        f"{key} was {then!r} when the state was saved and is {now!r} in this run",
                        "give the same parameter values (--seed, --set) as the run that saved it",
                    )
        if manifest["start_time"] != desc.start_time or Fraction(manifest["base_step"]) != desc.base_step:
            raise bad(
                "system",
                f"saved with start time {manifest['start_time']} s and base step {manifest['base_step']} s; this "
                f"run has {desc.start_time} s and {desc.base_step} s",
                "resume with the same start time and steps",
            )
        if not desc.stop_time > self.time:
            raise bad(
                "--stop-time",
                f"the run would stop at {desc.stop_time:g} s, not after the saved time {self.time:g} s",
                f"give a stop time after {self.time:g} s",
            )
        if not isinstance(self.values, list):
            raise bad(_MANIFEST, "its values are not a list", "save the state again")

    def _read(self, bad: Callable[[str, str, str], InputError]) -> tuple[Any, dict[str, bytes]]:
        """(the manifest, each component's state) of the file, every entry bounded before it is read."""
        try:
            with zipfile.ZipFile(self.path) as z:
                oversized = [i.filename for i in z.infolist() if i.file_size > MAX_ENTRY_BYTES]
                if oversized:
                    raise bad(
                        oversized[0],
                        f"inflates to more than {MAX_ENTRY_BYTES // 2**20} MiB, more than any state flexfmu saves",
                        "give a file written by flexfmu run --save-state",
                    )
                manifest = json.loads(z.read(_MANIFEST))
                return manifest, {name: z.read(f"components/{name}.bin") for name in manifest.get("components", {})}
        except (OSError, zipfile.BadZipFile, KeyError, ValueError, AttributeError, zlib.error) as e:
            raise bad(
                "--resume", f"not a state file flexfmu wrote ({e})", "give a file written by flexfmu run --save-state"
            ) from None

    def import_into(self, algorithm: FixedStepAlgorithm) -> int:
        """Hand the saved tick and moved values to this run's algorithm; returns the tick."""
        try:
            return algorithm.import_state(AlgorithmState(tick=self.tick, values=tuple(self.values)))
        except ValueError as e:
            raise InputError(
                Problem(
                    str(self.path),
                    _MANIFEST,
                    f"its values do not fit: {e}",
                    "resume the system the state was saved from",
                )
            ) from None

    def restore(self, components: Mapping[str, Simulator]) -> None:
        """Set each initialized component's FMU state and clock position to the saved ones."""
        for name, comp in components.items():
            comp.restore_state(self.states[name], self.entries[name])
