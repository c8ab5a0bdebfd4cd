"""Frames, rotor geometry and divergence for ``quetzal bench sim``: pure numpy, no C and no RotorPy.

RotorPy's world and body have z up and scalar-last quaternions. F = diag(1, -1, -1) takes NED to
NWU and FRD to FLU; it is a half turn about x, so RotorPy's quaternion is ours with y and z
negated, stored [x, y, z, w] (docs/benchmarks.md).
"""

from __future__ import annotations

import math

import numpy as np

FLIP = np.array([1.0, -1.0, -1.0])  # F, component-wise: NED <-> NWU, FRD <-> FLU
GRAVITY = 9.81                       # hard-coded in RotorPy's Multirotor; our plant is set to it


def quat_to_rotorpy(q_wxyz) -> np.ndarray:
    """Our body(FRD)-to-NED [w, x, y, z] as RotorPy's body(FLU)-to-NWU [x, y, z, w]."""
    q = np.asarray(q_wxyz, dtype=float)
    return np.stack([q[..., 1], -q[..., 2], -q[..., 3], q[..., 0]], axis=-1)


def quat_from_rotorpy(q_xyzw) -> np.ndarray:
    q = np.asarray(q_xyzw, dtype=float)
    return np.stack([q[..., 3], q[..., 0], -q[..., 1], -q[..., 2]], axis=-1)


def rotor_positions_frd(frame: int, arm_m: float) -> np.ndarray:
    """(4, 3) rotor positions, m, body FRD, in our numbering (docs/conventions.md)."""
    s = math.sqrt(0.5)
    xy = [(1, 0), (0, 1), (-1, 0), (0, -1)] if frame == 0 else [(s, s), (-s, s), (-s, -s), (s, -s)]
    return np.array([[arm_m * x, arm_m * y, 0.0] for x, y in xy])


def rotorpy_params(mass, inertia, frame, arm_m, kf, km, w_max=5000.0) -> dict:
    """A RotorPy ``quad_params`` dict for our airframe, with drag and rotor aerodynamics off."""
    pos = rotor_positions_frd(frame, arm_m) * FLIP
    return {
        "mass": mass, "Ixx": inertia[0], "Iyy": inertia[1], "Izz": inertia[2],
        "Ixy": 0.0, "Ixz": 0.0, "Iyz": 0.0, "num_rotors": 4,
        "rotor_pos": {f"r{i + 1}": pos[i] for i in range(4)},
        # RotorPy adds rotor_dir * kM w^2 about body +z (up): +1 is a rotor turning clockwise
        # seen from above, our 1 and 3.
        "rotor_directions": np.array([1, -1, 1, -1]), "rI": np.zeros(3),
        "c_Dx": 0.0, "c_Dy": 0.0, "c_Dz": 0.0,
        "k_eta": kf, "k_m": km, "k_d": 0.0, "k_z": 0.0, "k_h": 0.0, "k_flap": 0.0,
        # Moot: every step starts with the rotor-speed state at the command (see _rotorpy_steps).
        "tau_m": 0.03, "rotor_speed_min": 0.0, "rotor_speed_max": w_max, "motor_noise_std": 0.0,
    }


def rotor_sequence(n: int, step_s: float, w_hover: float) -> np.ndarray:
    """(n, 4) rotor speeds, rad/s, one row per step: hover plus roll (4 vs 2), pitch (1 vs 3)
    and yaw (2, 4 vs 1, 3) differentials. Cosines, so the rates they cause have zero mean and
    the vehicle turns some tens of degrees rather than tumbling."""
    t = np.arange(n) * step_s
    roll = 0.005 * np.cos(2 * math.pi * 0.4 * t)
    pitch = 0.010 * np.cos(2 * math.pi * 0.6 * t)
    yaw = 0.030 * np.cos(2 * math.pi * 0.25 * t)
    return w_hover * np.column_stack([1 + pitch - yaw, 1 - roll + yaw, 1 - pitch - yaw, 1 + roll + yaw])


def attitude_angle(qa_wxyz, qb_wxyz) -> np.ndarray:
    """Angle (rad) of the rotation from qa to qb; atan2 keeps it exact down to 1e-16 rad."""
    qa, qb = np.asarray(qa_wxyz, float), np.asarray(qb_wxyz, float)
    wa, va, wb, vb = qa[..., :1], qa[..., 1:], qb[..., :1], qb[..., 1:]
    w = (wa * wb + (va * vb).sum(-1, keepdims=True))[..., 0]
    v = wa * vb - wb * va - np.cross(va, vb)
    return 2.0 * np.arctan2(np.linalg.norm(v, axis=-1), np.abs(w))


def divergence(pos_a, q_a, pos_b, q_b) -> tuple[np.ndarray, np.ndarray]:
    """Per row: position distance (m) and attitude angle (deg) between two trajectories."""
    dp = np.linalg.norm(np.asarray(pos_a, float) - np.asarray(pos_b, float), axis=-1)
    return dp, np.degrees(attitude_angle(q_a, q_b))
