"""`flexfmu report paper-a-adaptive`: the self-tuning regulator over pendulum frequencies and noise
seeds (paper A, Figs 15-18), through flexfmu.sweep.

One module a part: cases (the experiments), metrics, runs (the sweeps), figures, targets,
markdown, report."""

from .cases import Pendulums, scenario_of
from .report import report

__all__ = ["Pendulums", "report", "scenario_of"]
