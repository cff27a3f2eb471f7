"""What a DCP master configures a slave with in CONFIGURATION: the time resolution, the data ids'
steps, inputs, outputs, scopes and network, and the parameters."""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

from .constants import DataType, Scope

Address = tuple[str, int]


@dataclass
class Configuration:
    """What the master configured in CONFIGURATION (cleared by CFG_clear and STC_reset)."""

    resolution: Fraction | None = None
    steps: dict[int, int] = field(default_factory=dict)  # data_id -> steps between its outputs
    inputs: dict[int, dict[int, tuple[int, DataType]]] = field(default_factory=dict)  # data_id -> pos -> (vr, type)
    outputs: dict[int, dict[int, int]] = field(default_factory=dict)  # data_id -> pos -> vr
    scope: dict[int, Scope] = field(default_factory=dict)
    target: dict[int, Address] = field(default_factory=dict)  # data_id -> where its outputs go
    source: dict[int, int] = field(default_factory=dict)  # data_id -> the port its inputs come to
    parameters: dict[int, Any] = field(default_factory=dict)  # vr -> value, applied at STC_configure
