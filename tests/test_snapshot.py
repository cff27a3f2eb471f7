"""A run's state saved at its stop time and a run resumed from it (flexfmu/master/snapshot.py): the
two halves give the whole run's rows bit for bit, FMI 2.0 and FMI 3.0 components alike (an FMI 3.0
one saved in Event Mode, at a tick of its clock); a state that cannot be saved, or a file that
does not fit the system, is refused before anything runs, naming the file and the fix."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest
from test_fmi3 import ADAPTIVE, spliced, stepped, system_with

from flexfmu import run_system
from flexfmu.cli import main
from flexfmu.importer.errors import InputError

SYSTEMS = Path(__file__).parent.parent / "systems"


def halves_match_the_whole(system: Path | str, tmp_path: Path, stop: float = 4.0) -> tuple[int, int]:
    """(rows of the second half, signals) after asserting both halves equal the whole run, bit for bit."""
    state = tmp_path / "middle.state"
    whole = run_system(system, seed=3, stop_time=stop)
    first = run_system(system, seed=3, stop_time=stop / 2, save_state=state)
    second = run_system(system, seed=3, stop_time=stop, resume=state)
    k = int(np.searchsorted(whole.time, stop / 2 - 1e-12))
    assert first.time[-1] == second.time[0] == stop / 2 and second.time[-1] == stop
    assert set(second.signals) == set(whole.signals)
    for name, values in whole.signals.items():
        assert np.array_equal(first[name], values[: k + 1]), name
        assert np.array_equal(second[name], values[k:]), name
    return len(second.time), len(whole.signals)


@pytest.mark.parametrize("system", ["paper_a/adaptive_drop.ssd", "paper_b/experiment1.ssd"])
def test_a_run_saved_at_its_middle_and_resumed_gives_the_whole_run_bit_for_bit(tmp_path, project_fmus, system):
    rows, signals = halves_match_the_whole(SYSTEMS / system, tmp_path)
    assert rows > 600 and signals > 10


def test_fmi3_components_with_clocks_resume_in_the_mode_they_were_saved_in(tmp_path, project_fmus, fmi3_fmus):
    """The controller at two steps per tick of its clock: at 2 s it has entered Event Mode for
    the tick there; ESPRIT and the supervisor tick every step."""
    sampled = {"LqgController", "EspritIdentifier", "Supervisor", "PendulumArm"}
    system = system_with(tmp_path, ADAPTIVE, {2: project_fmus, 3: fmi3_fmus}, sampled)
    halves_match_the_whole(stepped(system, "controller", "1/120"), tmp_path)
    with zipfile.ZipFile(tmp_path / "middle.state") as z:
        manifest = z.read("state.json").decode()
    assert '"event_mode": true' in manifest and '"steps": 240' in manifest  # the controller: 2 s of 1/120 s


def test_the_cli_saves_and_resumes_and_the_csv_rows_follow_on(tmp_path, project_fmus, capsys):
    system, state = SYSTEMS / "paper_b" / "experiment1.ssd", tmp_path / "s.state"
    csvs = [tmp_path / f"{k}.csv" for k in ("whole", "first", "second")]
    assert main(["run", str(system), "--stop-time", "2", "--output", str(csvs[0])]) == 0
    assert main(["run", str(system), "--stop-time", "1", "--output", str(csvs[1]), "--save-state", str(state)]) == 0
    assert f"wrote {state} (the state at t = 1 s)" in capsys.readouterr().out
    assert main(["run", str(system), "--stop-time", "2", "--output", str(csvs[2]), "--resume", str(state)]) == 0
    out = capsys.readouterr().out
    assert f"resuming from {state}" in out and "simulated 1 s in" in out  # from the saved time on
    whole, first, second = (c.read_text().splitlines() for c in csvs)
    assert first[0] == second[0] == whole[0]  # the header
    assert first[1:] + second[2:] == whole[1:] and len(whole) == 1002  # each row once, the one at 1 s twice


def test_a_state_that_cannot_be_saved_is_refused_before_the_run(tmp_path, project_fmus, feedthrough3):
    adaptive, state = SYSTEMS / ADAPTIVE, tmp_path / "s.state"
    with pytest.raises(InputError, match=r"s\.state: --save-state: the stop time 2\.005 s falls inside a component's"):
        run_system(adaptive, stop_time=2.005, save_state=state)
    plain = system_with(tmp_path, "paper_b/experiment1.ssd", {2: project_fmus}, set())
    with_foreign = spliced(plain, feedthrough3, ("strain_gauge", "measured_value"), ("algebraic", "coupling_torque"))
    with pytest.raises(InputError, match=r"component\(s\) splice cannot get and set their FMU state"):
        run_system(with_foreign, stop_time=0.1, save_state=state)
    with pytest.raises(
        InputError, match=r": --save-state: cannot be written\. Fix: give a file in a folder you can write"
    ):
        run_system(with_foreign.parent / "experiment1.ssd", stop_time=0.1, save_state=tmp_path)  # a folder
    assert not state.exists()


def test_a_state_file_that_does_not_fit_is_refused_naming_the_file_and_the_fix(tmp_path, project_fmus):
    adaptive, experiment1, state = SYSTEMS / ADAPTIVE, SYSTEMS / "paper_b" / "experiment1.ssd", tmp_path / "s.state"
    run_system(experiment1, stop_time=0.5, save_state=state)
    with pytest.raises(InputError) as refused:
        run_system(adaptive, stop_time=1.0, resume=state)
    assert "s.state: system: saved from system" in str(refused.value)
    assert "Fix: resume the system the state was saved from" in str(refused.value)
    with pytest.raises(InputError, match=r"--stop-time: the run would stop at 0\.5 s, not after the saved time 0\.5 s"):
        run_system(experiment1, stop_time=0.5, resume=state)
    with pytest.raises(InputError, match=r"component 'arm': tip_mass was 1\.69 when the state was saved and is 1\.5"):
        run_system(experiment1, stop_time=1.0, resume=state, parameters={"arm.tip_mass": 1.5})
    garbage = tmp_path / "garbage.state"
    garbage.write_text("not a zip")
    with pytest.raises(
        InputError, match=r"garbage\.state: --resume: not a state file flexfmu wrote .* Fix: give a file"
    ):
        run_system(experiment1, stop_time=1.0, resume=garbage)


class _Writes:
    """A pickle that, loaded by pickle.loads, would create a file."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self):
        return (open, (str(self.path), "w"))


def _forge(state: Path, forged: Path, change) -> Path:
    """A copy of the state file `state` whose arm entry is `change(its bytes)`."""
    with zipfile.ZipFile(state) as z, zipfile.ZipFile(forged, "w") as out:
        for item in z.infolist():
            data = z.read(item)
            out.writestr(item, change(data) if item.filename == "components/arm.bin" else data)
    return forged


def test_a_state_file_whose_entry_would_run_code_is_refused_and_runs_none(tmp_path, project_fmus):
    """Issue 44's attack: one component's entry replaced by a pickle that opens a file for writing.
    The FMU reads a state as data only (flexfmu/states.py): the resume stops at that
    component, naming the refusal, and the file is never created; a class name forged into the
    data is refused too. An entry that inflates past the bound is refused unread."""
    import pickle

    system = SYSTEMS / "paper_b" / "experiment1.ssd"
    state, forged, written = tmp_path / "honest.state", tmp_path / "forged.state", tmp_path / "written"
    run_system(system, stop_time=0.1, save_state=state)
    _forge(state, forged, lambda data: pickle.dumps(_Writes(written)))
    r = run_system(system, stop_time=0.2, resume=forged, check=False)
    assert r.failure is not None and r.failure.component == "arm" and "the state is a pickle" in r.failure.message
    assert not written.exists()
    forged_class = b'"object":"cli.run:command","state":{"dict":[]},"x"'  # a class name forged into the data
    _forge(state, forged, lambda data: data.replace(b'"dict"', forged_class, 1))
    r = run_system(system, stop_time=0.2, resume=forged, check=False)
    assert r.failure is not None and r.failure.component == "arm" and "no class of" in r.failure.message
    big = tmp_path / "big.state"
    with zipfile.ZipFile(state) as z, zipfile.ZipFile(big, "w", zipfile.ZIP_DEFLATED) as out:
        for item in z.infolist():
            out.writestr(item.filename, z.read(item) if item.filename != "components/arm.bin" else bytes(300 * 2**20))
    with pytest.raises(InputError, match="components/arm.bin: inflates to more than 256 MiB"):
        run_system(system, stop_time=0.2, resume=big)


def test_the_attack_through_an_fmi3_component_creates_nothing(tmp_path, project_fmus, fmi3_fmus):
    """The same pickle in the entry of an FMI 3.0 arm (fmi3DeserializeFMUState): refused, nothing created."""
    import pickle

    system = system_with(tmp_path, "paper_b/experiment1.ssd", {2: project_fmus, 3: fmi3_fmus}, {"GravityArm"})
    state, forged, written = tmp_path / "honest.state", tmp_path / "forged.state", tmp_path / "written"
    run_system(system, stop_time=0.1, save_state=state)
    _forge(state, forged, lambda data: pickle.dumps(_Writes(written)))
    r = run_system(system, stop_time=0.2, resume=forged, check=False)
    assert r.failure is not None and r.failure.component == "arm" and "the state is a pickle" in r.failure.message
    assert r.failure.call.startswith("fmi3") and not written.exists()


@pytest.mark.parametrize(
    "field, value, named",
    [
        ("tick", -50, "state.json: time"),
        ("tick", 10**12, "state.json: tick"),
        ("tick", 25.5, "state.json: tick"),
        ("tick", 10, "state.json: tick"),  # disagrees with the saved time
        ("time", float("nan"), "state.json: time"),
        ("time", "0.1", "state.json: time"),
        ("values", "none", "state.json: values"),
        ("base_step", "0", "state.json: tick"),
    ],
)
def test_a_hand_edited_state_file_is_refused_naming_the_field(tmp_path, project_fmus, field, value, named):
    """Issue 44: the manifest's own fields were not checked (a negative tick gave rows from -0.2 s,
    a NaN time blamed --stop-time, a string gave a TypeError traceback)."""
    import json

    system = SYSTEMS / "paper_b" / "experiment1.ssd"
    state, edited = tmp_path / "honest.state", tmp_path / "edited.state"
    run_system(system, stop_time=0.1, save_state=state)
    with zipfile.ZipFile(state) as z, zipfile.ZipFile(edited, "w") as out:
        for item in z.infolist():
            data = z.read(item)
            if item.filename == "state.json":
                manifest = json.loads(data)
                manifest[field] = value
                data = json.dumps(manifest).encode()
            out.writestr(item, data)
    with pytest.raises(InputError, match=named):
        run_system(system, stop_time=0.2, resume=edited)
