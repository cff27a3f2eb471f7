"""The thin pythonfmu layer that turns a flexfmu model into an FMI 2.0 co-simulation slave.

`ModelSlave` is imported on first use: the master's own code reads constants of this package's
modules (dependencies.py) without importing pythonfmu, which only the FMUs need."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .slave import ModelSlave

__all__ = ["ModelSlave"]


def __getattr__(name: str) -> Any:
    if name == "ModelSlave":
        from .slave import ModelSlave

        return ModelSlave
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
