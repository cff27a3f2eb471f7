"""Shared by the benchmark scripts: the best wall time of repeated calls (the least disturbed one on a
shared machine)."""

from __future__ import annotations

import time
from collections.abc import Callable


def best_wall(fn: Callable[[], object], repeat: int) -> float:
    walls = []
    for _ in range(repeat):
        started = time.perf_counter()
        fn()
        walls.append(time.perf_counter() - started)
    return min(walls)
