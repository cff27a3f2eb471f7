"""A saved state's bytes read back as data only. States are pickles (everything a model instance
holds: numbers, arrays, delay lines, random generators, this package's own objects), and a pickle
can name any function to call: a state file mailed around, or handed to fmi2DeSerializeFMUstate by
any host, could run code. `loads` admits only the plain containers, numpy's arrays, dtypes and
random generators, and classes of this package (never a function of it); anything else refuses
the whole state."""

from __future__ import annotations

import io
import pickle
from typing import Any

_PACKAGE = __name__.split(".", 1)[0]  # 'flexfmu', or 'flexfmu_<key>' inside an FMU
_BUILTINS = ("list", "dict", "tuple", "set", "frozenset", "bytearray", "complex", "slice", "range", "object")
_NUMPY = (
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"),
    ("numpy._core.multiarray", "scalar"),
    ("numpy.random._pickle", "__generator_ctor"),
    ("numpy.random._pickle", "__bit_generator_ctor"),
    ("numpy.random._pickle", "__randomstate_ctor"),
    ("numpy.random._generator", "Generator"),
    ("numpy.random.mtrand", "RandomState"),
    ("numpy.random._pcg64", "PCG64"),
    ("numpy.random._pcg64", "PCG64DXSM"),
    ("numpy.random._mt19937", "MT19937"),
    ("numpy.random._philox", "Philox"),
    ("numpy.random._sfc64", "SFC64"),
    ("numpy.random.bit_generator", "SeedSequence"),
    ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence"),  # Cython's: a SeedSequence from its state
)
ADMITTED = frozenset(
    {("builtins", n) for n in _BUILTINS}
    | {("collections", "deque"), ("collections", "OrderedDict"), ("copyreg", "_reconstructor")}
    | set(_NUMPY)
)


class RefusedState(pickle.UnpicklingError):
    """A state that names something other than data: it is not one this FMU saved."""


class _DataOnly(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in ADMITTED:
            return super().find_class(module, name)
        if module == _PACKAGE or module.startswith(_PACKAGE + "."):
            found = super().find_class(module, name)
            if isinstance(found, type):  # a class of ours: its instances' data is restored, no call
                return found
        raise RefusedState(f"the state names {module}.{name}, which no saved state holds: it is not one this FMU saved")


def loads(data: bytes) -> Any:
    """The state in `data`, refused (RefusedState) if it names anything but data."""
    return _DataOnly(io.BytesIO(data)).load()
