"""RotorPy's side of ``quetzal bench sim``: its ``Multirotor.step`` timed on a hover, and the
cross-check that feeds one rotor-speed sequence to both plants. RotorPy loads only when asked."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from quetzal.bench.sim_frames import (
    FLIP,
    GRAVITY,
    attitude_angle,
    divergence,
    quat_from_rotorpy,
    quat_to_rotorpy,
    rotor_sequence,
    rotorpy_params,
)
from quetzal.bench.sim_plant import _cffi, _vehicle, quetzal_trajectory


@dataclass(frozen=True)
class PeerSpeed:
    integrator: str
    steps: int
    seconds: float
    steps_per_s: float
    realtime_factor: float


@dataclass(frozen=True)
class CrossCheck:
    duration_s: float
    step_s: float
    rotorpy_integrator: str
    position_divergence_m: float    # at the end
    attitude_divergence_deg: float  # at the end: angle of the rotation between the attitudes
    max_position_divergence_m: float
    max_attitude_divergence_deg: float
    travel_m: float                 # for scale: how far the vehicle went
    max_rotation_deg: float         # and how far it turned from its start


def _airframe(of_plant: bool):
    """(mass, inertia, frame, arm, kF, kM) of the plant's vehicle, or of the firmware's airframe
    (the same GAUI 330X, and it needs no simulator in the extension)."""
    if of_plant:
        v = _vehicle(*_cffi())
        return v.mass_kg, list(v.inertia_kgm2), v.frame, v.arm_length_m, v.kf_n_s2, v.km_nm_s2
    from quetzal.core import lib

    a = lib.qz_airframe_gaui330x()
    return a.mass_kg, list(a.inertia_kgm2), int(a.frame), a.arm_length_m, a.kf_n_s2, a.km_nm_s2


def _rotorpy_vehicle(airframe, integrator_kwargs=None):
    """RotorPy's Multirotor for an airframe, and its hover rotor speed."""
    from rotorpy.vehicles.multirotor import Multirotor

    vehicle = Multirotor(rotorpy_params(*airframe), aero=False, integrator_kwargs=integrator_kwargs)
    return vehicle, math.sqrt(airframe[0] * GRAVITY / (4 * airframe[4]))


def _rotorpy_state(pos_ned, q_wxyz, w_rotor):
    return {"x": np.asarray(pos_ned, float) * FLIP, "v": np.zeros(3), "q": quat_to_rotorpy(q_wxyz),
            "w": np.zeros(3), "wind": np.zeros(3), "rotor_speeds": np.array(w_rotor, float)}


def _rotorpy_steps(vehicle, state, w_seq, step_s, record=False):
    out = []
    for w in w_seq:
        # With the rotor-speed state at the command, RotorPy's motor lag has nothing to act on.
        state["rotor_speeds"] = np.array(w, float)
        state = vehicle.step(state, {"cmd_motor_speeds": w}, step_s)
        if record:
            out.append((state["x"] * FLIP, quat_from_rotorpy(state["q"])))
    return state, out


def rotorpy_speed(seconds: float = 3.0) -> PeerSpeed:
    """RotorPy stepping a hover at 1 ms for about ``seconds`` of wall time, default integrator."""
    vehicle, w_h = _rotorpy_vehicle(_airframe(False))
    w, pilot = np.full(4, w_h), 200
    start = time.perf_counter()
    state, _ = _rotorpy_steps(vehicle, _rotorpy_state([0, 0, -10], [1, 0, 0, 0], w), [w] * pilot, 1e-3)
    n = max(pilot, int(seconds * pilot / (time.perf_counter() - start)))
    start = time.perf_counter()
    _rotorpy_steps(vehicle, state, [w] * n, 1e-3)
    elapsed = time.perf_counter() - start
    return PeerSpeed(f"solve_ivp {vehicle.integrator_kwargs}", n, elapsed, n / elapsed, n * 1e-3 / elapsed)


def cross_check(duration_s: float = 5.0, step_s: float = 1e-3) -> CrossCheck:
    """The same rotor speeds into both plants. RotorPy integrates with tight tolerances, so
    what remains is our RK4's error, rounding, and any difference in the model."""
    kwargs = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-12}
    vehicle, w_h = _rotorpy_vehicle(_airframe(True), kwargs)
    w_seq = rotor_sequence(int(round(duration_s / step_s)), step_s, w_h)
    pos_q, q_q = quetzal_trajectory(w_seq, step_s)
    _, rec = _rotorpy_steps(vehicle, _rotorpy_state(pos_q[0], q_q[0], w_seq[0]), w_seq, step_s, record=True)
    pos_r = np.vstack([pos_q[:1]] + [p for p, _ in rec])
    q_r = np.vstack([q_q[:1]] + [q for _, q in rec])
    dp, da = divergence(pos_q, q_q, pos_r, q_r)
    return CrossCheck(duration_s, step_s, f"solve_ivp {kwargs}", float(dp[-1]), float(da[-1]), float(dp.max()),
                      float(da.max()), float(np.linalg.norm(pos_q[-1] - pos_q[0])),
                      float(np.degrees(attitude_angle(q_q[:1], q_q)).max()))
