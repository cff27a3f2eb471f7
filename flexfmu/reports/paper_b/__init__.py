"""`flexfmu report paper-b`: paper B's Tables 2 to 4 and Figs 3 and 7 to 10 rebuilt from co-simulation.

Nine cases (experiment types 1-3 by the masses 1.150, 1.690, 2.930 kg) run over noise seeds at the
strain-gauge noise levels low, default and high, with the encoder read in quadrature (4096 counts
per revolution, systems/paper_b/encoder.ssv), and at default noise with the variants of what the
paper does not state: one count per pulse (1024), no quantization, a 50 ms hit, least squares'
difference spans, the paper's convergence test (Table 3). Each run has the three identifiers side by
side on the same measurements; each cell beyond 2x of the paper is listed with the variants in which
it is within 2x.
In experiment type 3 the identifiers take their first sample at the hit, as
systems/paper_b/experiment3.ssd binds (`identify_from`), and its times count from there, as the
paper's do; the same runs with `identify_from` set to 0 (weighing the link at rest before the hit,
our addition) are a variant the report runs explicitly and reports apart. The runs go through
flexfmu.sweep, so every run's signals are kept under OUT/runs/ and a second report reuses the runs
that completed. A convergence time is the time from which the estimate stays in the
band for the rest of the run ("reach and stay", as Table 2 defines it); the run lasts 5 s, so a
band not reached for good by then reads "> 5 s", as in the paper.

One module a part: cases, metrics, runs, summary, figures, markdown, report."""

from .cases import NOISE_LEVELS, within_factor_2
from .metrics import convergence_time
from .report import report

__all__ = ["NOISE_LEVELS", "convergence_time", "within_factor_2", "report"]
