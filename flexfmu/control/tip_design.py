"""Design of the tip controller of paper B's arm for a given tip mass (issue 16; neither paper has it).

The plant is the linearised model of eqs 1-2 behind the MotorServo's own position loop, five
states x = [θm, θm', z, θt, θt'] (z the servo's integral of its angle error), input u = θm* (the
motor angle command), a torque w on the link (gravity, −m g l cos θt, and disturbances), and the
measured outputs y = [θm, Γ]:

    J θm'' = kp (u − θm) + ki z − (kd + b) θm' − c (θm − θt),   z' = u − θm
    m l² θt'' = c (θm − θt) − ν θt' + m g l sin θ0 (θt − θ0) + w,   Γ = c (θm − θt)

(J = n² J_m reflected to the link side, as in MotorServo; the gravity term linearised about θ0).
It is sampled at Ts with a zero-order hold (python-control's c2d). The state feedback (control.place)
keeps the three poles of the servo where they are and moves the link's pair to damping ratio ζ at
`bandwidth_ratio` times the link's own natural frequency sqrt((c − m g l sin θ0)/(m l²)). A
Kalman filter (control.dlqe) estimates the states from the encoder (its quantization as white
noise of variance q²/12) and the strain gauges, with a white torque disturbance on the link as
process noise; the controller uses the current estimate, x̂ + M (y − C x̂).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..physics.gravity_link import GRAVITY, LINK_DAMPING, LINK_LENGTH, STIFFNESS
from ..precompute import precomputed


@dataclass(frozen=True)
class TipDesign:
    mass: float
    Ad: np.ndarray  # 5 x 5
    Bu: np.ndarray  # 5, the motor command
    Bw: np.ndarray  # 5, a torque on the link
    C: np.ndarray  # 2 x 5: θm, Γ
    K: np.ndarray  # 5: u = u_ref − K (x̂ − x_ref)
    L: np.ndarray  # 5 x 2: predictor gain (dlqe)
    M: np.ndarray  # 5 x 2: current-estimate gain, x̂c = x̂ + M (y − C x̂)
    poles: np.ndarray  # the closed loop's poles as designed, z-plane
    observer_poles: np.ndarray
    link_hz: float  # the link's natural frequency, open loop


def link_frequency(mass: float, length: float, stiffness: float, gravity: float, angle: float) -> float:
    """Natural frequency (rad/s) of the link on a motor held still, linearised about `angle`."""
    return math.sqrt((stiffness - mass * gravity * length * math.sin(angle)) / (mass * length * length))


def continuous_model(
    mass: float,
    length: float,
    stiffness: float,
    link_damping: float,
    gravity: float,
    angle: float,
    inertia: float,
    friction: float,
    kp: float,
    ki: float,
    kd: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B = [B_u B_w], C) of the linearised plant behind the servo, continuous time."""
    c, inertia_link = stiffness, mass * length * length
    A = np.array(
        [
            [0.0, 1.0, 0.0, 0.0, 0.0],
            [-(kp + c) / inertia, -(kd + friction) / inertia, ki / inertia, c / inertia, 0.0],
            [-1.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 1.0],
            [
                c / inertia_link,
                0.0,
                0.0,
                (-c + mass * gravity * length * math.sin(angle)) / inertia_link,
                -link_damping / inertia_link,
            ],
        ]
    )
    B = np.array([[0.0, 0.0], [kp / inertia, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0 / inertia_link]])
    C = np.array([[1.0, 0.0, 0.0, 0.0, 0.0], [c, 0.0, 0.0, -c, 0.0]])
    return A, B, C


@precomputed
def tip_design(
    mass: float,
    damping_ratio: float = 0.7,
    bandwidth_ratio: float = 1.0,
    length: float = LINK_LENGTH,
    stiffness: float = STIFFNESS,
    link_damping: float = LINK_DAMPING,
    gravity: float = GRAVITY,
    angle: float = math.pi / 4,
    inertia: float = 0.12,
    friction: float = 0.5,
    kp: float = 3000.0,
    ki: float = 15000.0,
    kd: float = 40.0,
    encoder_step: float = 2 * math.pi / 4096,
    torque_noise: float = 0.05,
    disturbance: float = 1.0,
    sample_time: float = 0.002,
) -> TipDesign:
    """The controller for tip mass `mass` (kg); the defaults are paper B's arm (Table 1), MotorServo's
    servo and the paper's sensors (4096 counts/rev, 0.05 N.m)."""
    import control

    if not mass > 0:
        raise ValueError(f"tip mass {mass!r}: must be > 0")
    if not 0 < damping_ratio < 1:
        raise ValueError(f"damping ratio {damping_ratio!r}: give a value between 0 and 1")
    A, B, C = continuous_model(mass, length, stiffness, link_damping, gravity, angle, inertia, friction, kp, ki, kd)
    sys_d = control.c2d(control.ss(A, B, C, np.zeros((2, 2))), sample_time, method="zoh")
    Ad, Bd = np.asarray(sys_d.A), np.asarray(sys_d.B)
    Bu, Bw = Bd[:, 0], Bd[:, 1]
    open_loop = np.linalg.eigvals(Ad)
    wn = link_frequency(mass, length, stiffness, gravity, angle)
    link_z = np.exp(complex(0.0, wn) * sample_time)
    link = int(np.argmin(np.abs(open_loop - link_z)))  # the link's pole, and its conjugate
    mate = int(np.argmin(np.abs(open_loop - np.conj(open_loop[link])) + (np.arange(len(open_loop)) == link)))
    servo = np.delete(open_loop, [link, mate])
    w_cl = bandwidth_ratio * wn
    s = w_cl * complex(-damping_ratio, math.sqrt(1 - damping_ratio**2))
    poles = np.concatenate([servo, np.exp(np.array([s, s.conjugate()]) * sample_time)])
    K = np.asarray(control.place(Ad, Bu.reshape(-1, 1), poles)).ravel()
    R = np.diag([encoder_step**2 / 12, torque_noise**2])
    L, P, observer = control.dlqe(Ad, Bw.reshape(-1, 1), C, np.array([[disturbance**2]]), R)
    P = np.asarray(P)
    M = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
    return TipDesign(float(mass), Ad, Bu, Bw, C, K, np.asarray(L), M, poles, np.asarray(observer), wn / (2 * math.pi))


GRID_RATIO = 1.02  # consecutive masses of the bank: a design is at most 1 % off the mass it serves


def grid_index(mass: float, ratio: float = GRID_RATIO) -> int:
    """k of the bank's mass ratio**k nearest `mass`."""
    return round(math.log(mass) / math.log(ratio))


@precomputed
def design_bank(low: float, high: float, ratio: float, *settings: float) -> dict[int, TipDesign]:
    """Designs for the masses ratio**k from `low` to `high` kg, each `tip_design(ratio**k, *settings)`
    (198 of them for 0.2-10 kg in 2 % steps, 1.4 s to compute, stored in the FMU at build time): an
    adapting controller switches among them without computing or importing anything."""
    first, last = math.ceil(math.log(low) / math.log(ratio)), math.floor(math.log(high) / math.log(ratio))
    return {k: tip_design(ratio**k, *settings) for k in range(first, last + 1)}


def closed_loop_poles(design: TipDesign, plant: TipDesign) -> np.ndarray:
    """Poles of `plant` (a design's model at the true mass) under the controller `design` (current
    estimator, the gravity feed-forward left out: it is an input, not a pole): 10 of them."""
    A, Bu, C = plant.Ad, plant.Bu, plant.C
    Ac, Bc, K, M = design.Ad, design.Bu, design.K, design.M
    # x+ = A x + Bu u;  x̂c = x̂ + M (C x − C x̂);  u = −K x̂c;  x̂+ = Ac x̂c + Bc u
    n = len(A)
    I = np.eye(n)
    top = np.hstack([A - np.outer(Bu, K) @ M @ C, -np.outer(Bu, K) @ (I - M @ C)])
    bottom = np.hstack([(Ac - np.outer(Bc, K)) @ M @ C, (Ac - np.outer(Bc, K)) @ (I - M @ C)])
    return np.linalg.eigvals(np.vstack([top, bottom]))


def z_to_s(z: np.ndarray, sample_time: float = 0.002) -> np.ndarray:
    return np.log(np.asarray(z, dtype=complex)) / sample_time
