"""A saved state as data only: the bytes of an FMU's serialized state (fmi2SerializeFMUstate,
fmi3SerializeFMUState, a state file's entries) and of the values an FMU stores at its build
(precompute.py), written and read without pickle.

A state is everything a model instance holds: numbers, strings, containers, numpy arrays and
random generators, and instances of this package's own classes (a design, a clock). `dumps`
writes it as UTF-8 JSON after the line `flexfmu-state/1`, each value in one documented form:

- null, true, false, numbers (an int as an int, a float with its shortest exact repr), strings,
  and lists, as JSON has them;
- every other value as an object of one tag: {"float": "nan" | "inf" | "-inf"}, {"tuple": [...]},
  {"set": [...]}, {"frozenset": [...]}, {"dict": [[key, value], ...]} (keys of any of these
  forms), {"deque": [...], "maxlen": n | null}, {"complex": [re, im]}, {"bytes": base64};
- a numpy array {"ndarray": base64 of its C-order bytes, "dtype": "<f8", "shape": [...]} and a
  numpy scalar {"scalar": base64, "dtype": ...}, of boolean, integer, float or complex dtypes;
- a numpy Generator {"generator": "PCG64", "state": its bit generator's state};
- an instance of this package's {"object": "control.lqg:Design", "state": its attributes, a
  {"dict": ...}}.

numpy is imported only where a state holds its values (a model without numpy's FMU carries none).
`loads` reads that and nothing else. It never imports a module named in the bytes (a class is
looked up among the modules of this package already imported, or of its pure-model subpackages)
and never calls the class: the instance is made by object.__new__ and given its attributes. A
state that is not this format (an old pickled state, which could name any function to call) is
refused with the reason, as a RefusedState.
"""

from __future__ import annotations

import base64
import collections
import importlib
import json
import math
import sys
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

MAGIC = b"flexfmu-state/1\n"
_PACKAGE = __name__.split(".", 1)[0]  # 'flexfmu', or 'flexfmu_<key>' inside an FMU
_IMPORTABLE = ("control", "physics", "models", "sampling", "model", "integrate")  # pure: no action on import
_KINDS = "biufc"  # boolean, signed and unsigned integer, float, complex
_GENERATORS = ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64")
_DEPTH = 200  # nesting deeper than any model's state


class RefusedState(ValueError):
    """Bytes that are not a state this FMU saved."""


def dumps(state: Any) -> bytes:
    """`state` in the data-only format (TypeError naming what it cannot hold)."""
    return MAGIC + json.dumps(_encode(state, 0), separators=(",", ":"), allow_nan=False).encode()


def loads(data: bytes) -> Any:
    """The state in `data`; RefusedState if it is not one this format holds."""
    data = bytes(data)
    if not data.startswith(MAGIC):
        if data[:1] == b"\x80":
            raise RefusedState(
                "the state is a pickle, as earlier flexfmu builds saved them: it is not read, since a pickle "
                "can run code; save the state again with this build"
            )
        raise RefusedState(f"the state does not start with {MAGIC.strip().decode()!r}: it is not one flexfmu saved")
    try:
        tree = json.loads(data[len(MAGIC) :])
        return _decode(tree, 0)
    except RefusedState:
        raise
    except (ValueError, TypeError, KeyError, IndexError, RecursionError) as e:
        raise RefusedState(f"the state is damaged: {type(e).__name__}: {e}") from None


# -- writing ---------------------------------------------------------------------------------------
def _encode(v: Any, depth: int) -> Any:
    if depth > _DEPTH:
        raise TypeError(f"a state nested deeper than {_DEPTH} levels")
    np: Any = sys.modules.get("numpy")  # none of its values without it
    if np is not None and isinstance(v, np.generic) and v.dtype.kind in _KINDS:  # before float: np.float64 is one
        return {"scalar": base64.b64encode(v.tobytes()).decode(), "dtype": v.dtype.str}
    if v is None or isinstance(v, (bool, int, str)):
        return v
    if isinstance(v, float):
        return v if math.isfinite(v) else {"float": repr(v)}
    d = depth + 1
    if isinstance(v, list):
        return [_encode(x, d) for x in v]
    if isinstance(v, tuple):
        return {"tuple": [_encode(x, d) for x in v]}
    if isinstance(v, (set, frozenset)):
        return {type(v).__name__: [_encode(x, d) for x in v]}
    if isinstance(v, dict):
        return {"dict": [[_encode(k, d), _encode(x, d)] for k, x in v.items()]}
    if isinstance(v, collections.deque):
        return {"deque": [_encode(x, d) for x in v], "maxlen": v.maxlen}
    if isinstance(v, complex):
        return {"complex": [_encode(v.real, d), _encode(v.imag, d)]}
    if isinstance(v, bytes):
        return {"bytes": base64.b64encode(v).decode()}
    if np is not None and isinstance(v, np.ndarray) and v.dtype.kind in _KINDS:
        raw = np.ascontiguousarray(v).tobytes()
        return {"ndarray": base64.b64encode(raw).decode(), "dtype": v.dtype.str, "shape": list(v.shape)}
    if np is not None and isinstance(v, np.random.Generator):
        bits = v.bit_generator
        return {"generator": type(bits).__name__, "state": _encode(bits.state, d)}
    return _encode_object(v, d)


def _encode_object(v: Any, depth: int) -> Any:
    cls = type(v)
    module = cls.__module__
    if not (module == _PACKAGE or module.startswith(_PACKAGE + ".")) or not hasattr(v, "__dict__"):
        raise TypeError(f"a state cannot hold a {module}.{cls.__qualname__}")
    where = module[len(_PACKAGE) + 1 :] if module != _PACKAGE else ""
    return {"object": f"{where}:{cls.__qualname__}", "state": _encode(dict(vars(v)), depth)}


# -- reading ---------------------------------------------------------------------------------------
def _decode(v: Any, depth: int) -> Any:
    if depth > _DEPTH:
        raise RefusedState(f"the state is nested deeper than {_DEPTH} levels")
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    d = depth + 1
    if isinstance(v, list):
        return [_decode(x, d) for x in v]
    if not isinstance(v, dict) or not v:
        raise RefusedState(f"the state holds {type(v).__name__} {v!r}, which is no value of its format")
    tag = next(iter(v))
    reader = _READERS.get(tag)
    if reader is None:
        raise RefusedState(f"the state holds a value tagged {tag!r}, which is no tag of its format")
    return reader(v, d)


def _float(v: dict[str, Any], depth: int) -> float:
    text = v["float"]
    if text not in ("nan", "inf", "-inf"):
        raise RefusedState(f"the state holds the float {text!r}: only nan, inf and -inf are written so")
    return float(text)


def _items(v: dict[str, Any], tag: str, depth: int) -> list[Any]:
    items = v[tag]
    if not isinstance(items, list):
        raise RefusedState(f"the state's {tag} holds {type(items).__name__}, not a list")
    return [_decode(x, depth) for x in items]


def _dict(v: dict[str, Any], depth: int) -> dict[Any, Any]:
    pairs = v["dict"]
    if not isinstance(pairs, list) or not all(isinstance(p, list) and len(p) == 2 for p in pairs):
        raise RefusedState("the state's dict is not a list of [key, value] pairs")
    return {_decode(k, depth): _decode(x, depth) for k, x in pairs}


def _deque(v: dict[str, Any], depth: int) -> collections.deque[Any]:
    maxlen = v.get("maxlen")
    if maxlen is not None and not (isinstance(maxlen, int) and maxlen >= 0):
        raise RefusedState(f"the state's deque has maxlen {maxlen!r}")
    return collections.deque(_items(v, "deque", depth), maxlen)


def _dtype(text: Any) -> np.dtype[Any]:
    import numpy as np

    dtype = np.dtype(text) if isinstance(text, str) else None
    if dtype is None or dtype.kind not in _KINDS or dtype.fields is not None or dtype.subdtype is not None:
        raise RefusedState(f"the state holds an array of dtype {text!r}: only boolean and numeric ones are saved")
    return dtype


def _array(v: dict[str, Any], depth: int) -> np.ndarray:
    import numpy as np

    dtype, shape = _dtype(v["dtype"]), v["shape"]
    if not (isinstance(shape, list) and all(isinstance(n, int) and n >= 0 for n in shape)):
        raise RefusedState(f"the state holds an array of shape {shape!r}")
    raw = base64.b64decode(v["ndarray"], validate=True)
    if len(raw) != math.prod(shape) * dtype.itemsize:
        raise RefusedState(f"the state's array of shape {shape} and dtype {dtype.str} has {len(raw)} bytes")
    return np.frombuffer(raw, dtype).reshape(shape).copy()


def _scalar(v: dict[str, Any], depth: int) -> Any:
    import numpy as np

    dtype = _dtype(v["dtype"])
    raw = base64.b64decode(v["scalar"], validate=True)
    if len(raw) != dtype.itemsize:
        raise RefusedState(f"the state's {dtype.str} scalar has {len(raw)} bytes")
    return np.frombuffer(raw, dtype)[0]


def _generator(v: dict[str, Any], depth: int) -> np.random.Generator:
    import numpy as np

    name = v["generator"]
    if name not in _GENERATORS:
        raise RefusedState(f"the state holds a random generator {name!r}: not one of numpy's {_GENERATORS}")
    bits = getattr(np.random, name)()
    bits.state = _decode(v["state"], depth)
    return np.random.Generator(bits)


def _object(v: dict[str, Any], depth: int) -> Any:
    cls = _class(v["object"])
    attributes = _decode(v["state"], depth)
    if not isinstance(attributes, dict) or not all(isinstance(k, str) for k in attributes):
        raise RefusedState(f"the state's {v['object']} has attributes that are not named")
    made: Any = object.__new__(cls)
    made.__dict__.update(attributes)
    return made


def _class(name: Any) -> type:
    """The class `module:qualname` of this package: looked up, never imported beyond its pure
    subpackages, never called."""
    where, _, qualname = name.partition(":") if isinstance(name, str) else ("", "", "")
    module_name = f"{_PACKAGE}.{where}" if where else _PACKAGE
    module = sys.modules.get(module_name)
    if module is None and where.split(".", 1)[0] in _IMPORTABLE and all(p.isidentifier() for p in where.split(".")):
        try:
            module = importlib.import_module(module_name)
        except ImportError:
            module = None
    found: Any = module
    for part in qualname.split(".") if module is not None else ():  # vars(): no attribute hook runs
        found = vars(found).get(part) if hasattr(found, "__dict__") else None
    ours = isinstance(found, type) and all(c is object or c.__module__.startswith(_PACKAGE) for c in found.__mro__)
    if not ours or found.__new__ is not object.__new__ or "__slots__" in vars(found):
        raise RefusedState(f"the state names {name!r}, which is no class of {_PACKAGE} whose state it could hold")
    return found


_READERS = {
    "float": _float,
    "tuple": lambda v, d: tuple(_items(v, "tuple", d)),
    "set": lambda v, d: set(_items(v, "set", d)),
    "frozenset": lambda v, d: frozenset(_items(v, "frozenset", d)),
    "dict": _dict,
    "deque": _deque,
    "complex": lambda v, d: complex(*_items(v, "complex", d)),
    "bytes": lambda v, d: base64.b64decode(v["bytes"], validate=True),
    "ndarray": _array,
    "scalar": _scalar,
    "generator": _generator,
    "object": _object,
}
