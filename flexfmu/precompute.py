"""Slow pure functions of parameters, computed once when an FMU is built and read back at start-up.

A function decorated with `@precomputed` (a controller bank, the eq. 13 table, a filter's
coefficients) returns the same value for the same arguments. `flexfmu build` runs each model on
its defaults once (flexfmu/packaging/probe.py) with `start_recording()` on, and stores every value so
computed in the FMU, beside this module (PRECOMPUTED_FILE). At start-up a call whose arguments are
stored returns the stored value without computing, or importing what the computation needs
(python-control, scipy.signal); a call with other arguments (a parameter set to another value) is
computed as before. Either way the value is then kept for the rest of the process, so that a sweep
worker or a system of several instances computes it once.

Values are numpy arrays, plain Python values and instances of this package's classes, stored in
the data-only format of flexfmu/states.py: reading the file runs nothing it names.
"""

from __future__ import annotations

import functools
import inspect
import os
from collections.abc import Callable
from typing import Any, TypeVar

from . import states

PRECOMPUTED_FILE = "precomputed.state"
_PACKAGE = __name__.rpartition(".")[0]  # 'flexfmu', or 'flexfmu_<key>' inside an FMU
_HERE = os.path.dirname(os.path.abspath(__file__))

_stored: dict[str, Any] | None = None
_recorded: dict[str, Any] | None = None

F = TypeVar("F", bound=Callable[..., Any])


def _stored_values() -> dict[str, Any]:
    global _stored
    if _stored is None:
        path = os.path.join(_HERE, PRECOMPUTED_FILE)
        try:
            with open(path, "rb") as f:
                _stored = states.loads(f.read())
        except FileNotFoundError:
            _stored = {}
    return _stored


def precomputed(fn: F) -> F:
    """Store `fn`'s values at build time, look them up at run time, keep them per process."""
    signature = inspect.signature(fn)
    module = fn.__module__
    if module.startswith(_PACKAGE + "."):  # the same key in flexfmu and in an FMU's flexfmu_<key>
        module = module[len(_PACKAGE) + 1 :]
    name = f"{module}.{fn.__qualname__}"
    cache: dict[str, Any] = {}

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        bound = signature.bind(*args, **kwargs)
        bound.apply_defaults()
        key = f"{name}{bound.args!r}{sorted(bound.kwargs.items())!r}"
        if key not in cache:
            stored = _stored_values()
            cache[key] = stored[key] if key in stored else fn(*bound.args, **bound.kwargs)
        if _recorded is not None:
            _recorded[key] = cache[key]
        return cache[key]

    wrapper.uncached = fn  # type: ignore[attr-defined]
    return wrapper  # type: ignore[return-value]


def start_recording() -> None:
    """From now on, remember every value a precomputed function returns (the build's probe)."""
    global _recorded
    _recorded = {}


def write_recorded(path: str) -> int:
    """Write what was recorded to `path` (a PRECOMPUTED_FILE); returns how many values."""
    values = _recorded or {}
    with open(path, "wb") as f:
        f.write(states.dumps(values))
    return len(values)
