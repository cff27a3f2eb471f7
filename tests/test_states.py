"""A saved state is data (flexfmu/states.py): what a model holds goes through the format and
back equal, and bytes that are not that format (a pickle that would open a file for writing, a
forged class name, a damaged array) are refused with the reason, nothing created, nothing run; the
same through a C host's fmi2DeSerializeFMUstate / fmi3DeserializeFMUState and fmi*SetFMUState."""

from __future__ import annotations

import collections
import json
import pickle
from pathlib import Path

import numpy as np
import pytest

from flexfmu import states
from flexfmu.control.lqg import Design
from flexfmu.sampling import SampleClock


class _Writes:
    """A pickle that, loaded by pickle.loads, would create a file."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self):
        return (open, (str(self.path), "w"))


def _forged(tree) -> bytes:
    return states.MAGIC + json.dumps(tree).encode()


def test_what_a_model_holds_reads_back_equal():
    rng = np.random.default_rng(7)
    rng.normal(size=3)
    clock = SampleClock(0.0, 0.002)
    clock.next = 5
    state = {
        "numbers": [1, -(2**70), 0.1, float("inf"), float("-inf"), True, None, "θ"],
        "nan": float("nan"),
        "tuple keys": {(1, 2.5): "a", 0.0: (), -81: frozenset({1})},
        "deque": collections.deque([1.0, 2.0], maxlen=3),
        "array": np.arange(12, dtype=np.int32).reshape(3, 4)[:, ::2],  # not contiguous
        "complex": np.array([1 + 2j]),
        "scalar": np.float64(0.25),
        "rng": rng,
        "clock": clock,
        "bytes": b"\x00\xff",
        "set": {3},
        "z": 2 - 1j,
    }
    back = states.loads(states.dumps(state))
    assert back["numbers"] == state["numbers"] and np.isnan(back["nan"])
    assert back["tuple keys"] == state["tuple keys"] and back["deque"] == state["deque"]
    assert back["deque"].maxlen == 3 and back["set"] == {3} and back["z"] == 2 - 1j and back["bytes"] == b"\x00\xff"
    for key in ("array", "complex"):
        assert back[key].dtype == state[key].dtype and np.array_equal(back[key], state[key])
    assert type(back["scalar"]) is np.float64 and back["scalar"] == 0.25
    assert back["rng"].normal() == rng.normal()  # the generator goes on where it was
    assert type(back["clock"]) is SampleClock and vars(back["clock"]) == vars(clock)


def test_a_design_object_reads_back_without_its_constructor_running(monkeypatch):
    design = object.__new__(Design)
    design.__dict__.update({"gain": np.eye(2), "name": "d"})
    monkeypatch.setattr(Design, "__init__", lambda self, *a, **k: pytest.fail("the constructor ran"))
    back = states.loads(states.dumps({"d": design}))["d"]
    assert type(back) is Design and np.array_equal(back.gain, np.eye(2)) and back.name == "d"


def test_a_pickled_state_is_refused_and_runs_nothing(tmp_path):
    target = tmp_path / "written_by_the_state"
    with pytest.raises(states.RefusedState, match=r"the state is a pickle, .*it is not read, since a pickle can run"):
        states.loads(pickle.dumps({"model": _Writes(target)}))
    assert not target.exists()


@pytest.mark.parametrize(
    "tree, said",
    [
        ({"object": "cli.run:command", "state": {"dict": []}}, r"'cli.run:command', which is no class of flexfmu"),
        ({"object": ":__getattr__", "state": {"dict": []}}, "no class of flexfmu"),
        ({"object": "../os:system", "state": {"dict": []}}, "no class of flexfmu"),
        ({"object": "control.lqg:np", "state": {"dict": []}}, "no class of flexfmu"),  # a module it imports
        ({"object": "sampling:SampleClock", "state": [1]}, "attributes that are not named"),
        ({"ndarray": "AAAA", "dtype": "|O", "shape": [1]}, "dtype '|O': only boolean and numeric"),
        ({"ndarray": "AAAA", "dtype": "<f8", "shape": [1]}, "has 3 bytes"),
        ({"ndarray": "AAAA", "dtype": "<f8", "shape": [-1]}, "shape"),
        ({"generator": "os", "state": {"dict": []}}, "not one of numpy's"),
        ({"eval": "1"}, "tagged 'eval', which is no tag"),
        ({"float": "1e999"}, "only nan, inf and -inf"),
        ({"deque": [], "maxlen": -1}, "maxlen -1"),
        ({"dict": [[{"list": []}, 1]]}, "tagged 'list'"),
        ({"dict": [[[1], 2]]}, "damaged: TypeError"),  # a list is no key
    ],
)
def test_a_forged_value_is_refused_naming_what_it_holds(tree, said):
    with pytest.raises(states.RefusedState, match=said):
        states.loads(_forged({"dict": [["model", tree]]}))


def test_damaged_and_foreign_bytes_are_refused():
    with pytest.raises(states.RefusedState, match="does not start with 'flexfmu-state/1'"):
        states.loads(b'{"dict": []}')
    with pytest.raises(states.RefusedState, match="damaged"):
        states.loads(states.dumps({"a": 1})[:-3])
    deep = states.MAGIC + b"[" * 100000 + b"]" * 100000
    with pytest.raises(states.RefusedState):
        states.loads(deep)


def test_what_a_state_cannot_hold_is_named_when_saving():
    with pytest.raises(TypeError, match="a state cannot hold a builtins.function"):
        states.dumps({"f": lambda: None})
    with pytest.raises(TypeError, match="cannot hold a numpy.ndarray"):
        states.dumps({"objects": np.array([object()])})


# -- through a C host --------------------------------------------------------------------------------
def _host_refuses(run, importer, fmu, tmp_path: Path, data: bytes, said: str):
    loaded = tmp_path / "state.bin"
    loaded.write_bytes(data)
    done = run(importer, fmu, {"@load": str(loaded)})
    assert done.returncode == 9, (done.returncode, done.stderr)
    assert said in done.stderr, done.stderr


@pytest.mark.integration
def test_a_c_host_handing_a_pickle_or_a_forged_state_to_an_fmi2_fmu_is_refused(c_importer, project_fmus, tmp_path):
    from test_c_host import run_in_c

    target = tmp_path / "written_by_the_state"
    fmu = project_fmus["GravityArm"]
    _host_refuses(run_in_c, c_importer, fmu, tmp_path, pickle.dumps(_Writes(target)), "the state is a pickle")
    forged = _forged({"dict": [["model", {"object": "cli.run:command", "state": {"dict": []}}]]})
    _host_refuses(run_in_c, c_importer, fmu, tmp_path, forged, "'cli.run:command', which is no class of")
    assert not target.exists()


@pytest.mark.integration
def test_a_c_host_handing_a_pickle_to_an_fmi3_fmu_is_refused(c_importer3, fmi3_fmus, tmp_path):
    from test_fmi3 import run_in_c3

    target = tmp_path / "written_by_the_state"

    def run(importer, fmu, settings):
        return run_in_c3(importer, fmu, {}, 0.002, load=settings["@load"])

    _host_refuses(
        run, c_importer3, fmi3_fmus["Sensor"], tmp_path, pickle.dumps(_Writes(target)), "the state is a pickle"
    )
    assert not target.exists()
