"""The critical region of the s-plane (paper A, Fig. 13), as constants.

flexfmu.control.adaptation.critical_region() derives them from the closed loop of the rigid design
with the free pendulum over 1.5 to 2.5 Hz, with margins; tests/test_paper_a_adaptive.py checks that
they still agree. They live here, free of imports, so that models can use them as defaults.
"""

REGION_F_MIN, REGION_F_MAX, REGION_ZETA_MIN, REGION_ZETA_MAX = 1.4, 2.83, -0.15, 0.04
# Less damped than this, a detection holds the onset of a swing (the window fits it as growing) and its
# frequency is still settling: the supervisor does not identify from it (flexfmu/models/supervisor.py).
STEADY_DAMPING = -0.05
