"""Paper B's single flexible link moving in a vertical plane: the constants of its Table 1 and its
sampling time, written here once. The arm (flexfmu/models/gravity_arm.py), the identifiers
(mass_identifiers.py), the tip controller and its design (tip_controller.py, flexfmu/control/
tip_design.py) and the paper B report take their defaults from here."""

LINK_LENGTH = 1.045  # m, l
STIFFNESS = 2498.2  # N.m/rad, c: the coupling torque is c (θm − θt)
LINK_DAMPING = 0.2  # N.m.s/rad, ν
GRAVITY = 9.81  # m/s2, g
SAMPLE_TIME = 0.002  # s, Ts of the encoder, the strain gauges and the identifiers
