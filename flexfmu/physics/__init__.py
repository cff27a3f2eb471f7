"""The equations of paper A's arm, free of simulation state and of FMI: the finite-element beam and
its fit (flexible_arm.py), and the linearised arm with the pendulum (linear_plant.py). Both the
simulator (flexfmu/models/pendulum_arm.py) and the controller design (flexfmu/control/lqg.py) use
them; neither of those two packages imports the other's modules for it."""
