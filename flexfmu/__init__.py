"""flexfmu: FMI 2.0 co-simulation components and a master for flexible-link robot arms.

The runtime part (models, variables, fmi) is what an FMU carries; it imports nothing of the master
or of fmpy. The master and build tools are loaded on first use.
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

__all__ = ["__version__", "build_fmus", "build_missing", "run_system", "load_system", "Result", "sweep"]

_LAZY = {
    "build_fmus": (".packaging.builder", "build_fmus"),
    "run_system": (".api", "run_system"),
    "build_missing": (".api", "build_missing"),
    "load_system": (".ssp.resolving", "load_system"),
    "Result": (".master.result", "Result"),
    "sweep": (".sweeps", "sweep"),
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        return getattr(importlib.import_module(module, __name__), attr)
    raise AttributeError(f"module 'flexfmu' has no attribute {name!r}")
