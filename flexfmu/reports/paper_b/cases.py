"""The experiments of the report: masses, bands, noise levels, encoders, and the paper's Tables 2-4."""

from __future__ import annotations

import math

from ... import project

SYSTEMS = project.SYSTEMS / "paper_b"
MASSES = (1.150, 1.690, 2.930)
EXPERIMENTS = (1, 2, 3)
BANDS = (0.10, 0.05, 0.02)
IDENTIFIERS = ("algebraic", "least_squares", "filtered_least_squares")
NOISE_LEVELS = {"low": 0.05 / 3, "default": 0.05, "high": 0.15}  # strain-gauge noise, N.m
ENCODERS = {"4096": 4, "1024": 1}  # counts per pulse of the 1024-line encoder: quadrature (the default), one
IDEAL_LINES = 10**9  # an encoder of 1e9 lines (a count of 1.6e-9 rad): the runs without quantization
PAPER_TEST = {"algebraic.window": 150, "algebraic.delta": 0.015}  # the paper's convergence test (Table 3)
HIT_TIME = 0.2  # s, the hit of experiment type 3 (trajectory.hit_time in systems/paper_b/experiment3.ssd)
HORIZON = 5.0
CUTOFFS = (2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 39.0)
SPANS = (2, 5, 10, 15, 30)  # least squares' difference spans measured beside 1 and 20 (fewer seeds)
LONG_HIT = 0.05  # s, a contact five times the default 10 ms of systems/paper_b/experiment3.ssd

# The paper's numbers (s); None is "> 5 s".
PAPER_TABLE2 = {  # algebraic identifier: [experiment][mass] -> (10 %, 5 %, 2 %)
    1: {1.150: (0.57, 0.77, 1.08), 1.690: (0.33, 0.61, 1.27), 2.930: (0.29, 0.39, 0.58)},
    2: {1.150: (0.68, 0.84, 1.24), 1.690: (0.40, 0.65, 0.88), 2.930: (0.58, 0.73, 1.16)},
    3: {1.150: (0.022, 0.028, 0.030), 1.690: (0.036, 0.132, 0.238), 2.930: (0.048, 0.050, 0.196)},
}
PAPER_TABLE3 = {1.150: (0.90, 3.99), 1.690: (0.63, 4.61), 2.930: (0.65, 1.06)}  # time (s), error (%)
PAPER_TABLE4 = {  # plain least squares
    1: {1.150: (2.30, None, None), 1.690: (2.15, None, None), 2.930: (2.34, None, None)},
    2: {1.150: (1.30, 1.45, 2.94), 1.690: (1.30, 1.46, None), 2.930: (1.40, 1.42, 2.95)},
    3: {1.150: (1.92, 4.27, None), 1.690: (3.27, None, None), 2.930: (0.49, 3.70, None)},
}


def within_factor_2(ours: float, paper: float | None) -> str:
    """Whether a cell is reproduced: both '> 5 s', or both finite and within a factor of 2."""
    paper = math.inf if paper is None else paper
    if math.isinf(ours) and math.isinf(paper):
        return "yes (both > 5 s)"
    if math.isinf(ours) or math.isinf(paper) or math.isnan(ours):
        return "not reproduced"
    ratio = ours / paper if paper > 0 else math.inf
    return f"x{ratio:.2f}" + ("" if 0.5 <= ratio <= 2 else " not reproduced")


AT_REST = {f"{i}.identify_from": [0.0] for i in IDENTIFIERS}  # type 3 weighed from t = 0, at rest before the hit
OUTPUTS = tuple(f"{i}.mass_estimate" for i in IDENTIFIERS) + ("algebraic.convergence_count",)
