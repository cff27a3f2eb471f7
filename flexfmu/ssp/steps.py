"""The step grid's arithmetic: steps written as decimals or fractions, and the base tick that
every component's step is a whole number of."""

from __future__ import annotations

import math
from fractions import Fraction

MIN_STEP = Fraction(1, 10**9)  # s
WARN_TICKS, MAX_TICKS = 10**7, 10**9  # base ticks of a run: warned above, refused above (unless forced)
MAX_TICKS_PER_STEP = 10**4  # a component step of more base steps than this is a mistake, not a design


def parse_step(text: str) -> Fraction:
    """'0.002' or '1/60' -> an exact fraction of a second (a decimal to the nearest fraction with a
    denominator up to 10^9)."""
    text = text.strip()
    try:
        exact = Fraction(text)
    except (ValueError, ZeroDivisionError):
        raise ValueError(f"step {text!r} is not a finite number of seconds") from None
    if exact <= 0:
        raise ValueError(f"step {text!r} must be positive")
    if exact < MIN_STEP:
        raise ValueError(f"step {text!r} is shorter than {float(MIN_STEP):g} s, the finest step flexfmu takes")
    return exact if "/" in text else exact.limit_denominator(10**9)


def shared_step(steps: dict[str, Fraction]) -> Fraction:
    """The largest step that divides every one of `steps`."""
    return Fraction(
        math.gcd(*(s.numerator for s in steps.values())), math.lcm(*(s.denominator for s in steps.values()))
    )
