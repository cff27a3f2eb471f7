"""The thin pythonfmu layer that turns a flexfmu model into an FMI 2.0 co-simulation slave."""

from .slave import ModelSlave

__all__ = ["ModelSlave"]
