"""Fixed-step integration shared by the models."""

from __future__ import annotations

from collections.abc import Callable, Sequence

State = tuple[float, ...]


def rk4(
    derivatives: Callable[[float, Sequence[float]], Sequence[float]], state: State, step_size: float, substeps: int
) -> State:
    """Integrate x' = derivatives(s, x) over one step with `substeps` classical Runge-Kutta steps;
    s is the time since the start of the step."""
    h = step_size / substeps
    half, sixth = 0.5 * h, h / 6
    x = list(state)
    for i in range(substeps):
        s = i * h
        k1 = derivatives(s, x)
        k2 = derivatives(s + half, [xi + half * k for xi, k in zip(x, k1)])
        k3 = derivatives(s + half, [xi + half * k for xi, k in zip(x, k2)])
        k4 = derivatives(s + h, [xi + h * k for xi, k in zip(x, k3)])
        x = [xi + sixth * (a + 2 * b + 2 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)]
    return tuple(x)
