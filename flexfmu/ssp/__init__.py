"""SSP 1.0 systems: reading (.ssd/.ssp to a `SystemDocument`), resolving (its FMUs, the step
grid and the checks, to a `SystemDescription`), writing (ssd_writer, connectors) and export (the
.ssp archive, the whole-system FMU, the FMU copies that carry bound values)."""

from __future__ import annotations

from .reading import NS, SystemDocument, read_document
from .resolving import load_system, resolve
from .steps import MAX_TICKS, parse_step

__all__ = ["NS", "SystemDocument", "read_document", "load_system", "resolve", "MAX_TICKS", "parse_step"]
