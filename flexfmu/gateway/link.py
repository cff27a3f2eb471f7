"""What both hardware gateways (gateway/udp_gateway.py's UdpGateway and dcp/gateway.py's DcpGateway)
take of their parameters alike: the policy for outputs that do not come in time, the timeout, and the
comma-separated lists of signals."""

from __future__ import annotations

import math
from typing import Any


def check_link(policy: str, timeout: float) -> None:
    """A ValueError naming the parameter if `policy` is not 'hold' or 'discard', or `timeout` no finite time > 0."""
    if policy not in ("hold", "discard"):
        raise ValueError(f"parameter 'policy' = {policy!r}: give 'hold' or 'discard'")
    if not (math.isfinite(timeout) and timeout > 0):
        raise ValueError(f"parameter 'timeout' = {timeout!r} s: must be > 0")


def chosen_signals(model: Any, name: str, most: int) -> list[str]:
    """The signal names of `model`'s comma-separated parameter `name`, at most `most` of them."""
    chosen = [x.strip() for x in getattr(model, name).split(",") if x.strip()]
    if len(chosen) > most:
        raise ValueError(f"parameter {name!r} = {getattr(model, name)!r}: at most {most} signals")
    return chosen
