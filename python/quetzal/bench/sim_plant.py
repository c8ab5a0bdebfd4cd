"""Our side of ``quetzal bench sim``: the C plant and the lockstep runner ``qs_run``, timed on a
tethered hover, and the plant alone under a rotor-speed sequence for the cross-check."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from quetzal.bench.sim_frames import GRAVITY

MOTOR_LAG_OFF_S = 1e12               # our motor time constants in the cross-check, s
_ERR = 256


@dataclass(frozen=True)
class LoopSpeed:
    mount: str
    throttle: float            # the ground station's command, 0..1
    thrust_over_weight: float  # mean over the run's second half
    height_m: float            # mean height above the start over the second half
    max_tilt_deg: float        # largest angle between body z and world z
    steps: int                 # loop steps of one run
    best_s: float
    steps_per_s: float
    realtime_factor: float


def _cffi():
    from quetzal.core import ffi, lib

    missing = [n for n in ("qs_run", "qs_plant_init", "qs_plant_step") if not hasattr(lib, n)]
    if missing:
        raise RuntimeError(f"quetzal's extension has no {', '.join(missing)}; rebuild it with `make venv`")
    return ffi, lib


def _vehicle(ffi, lib):
    veh = ffi.new("QsVehicleParams *")
    lib.qs_vehicle_default_params(veh)
    return veh


def _plant(ffi, lib, veh, kind):
    mount, plant, err = ffi.new("QsMountParams *"), ffi.new("QsPlant *"), ffi.new("char[]", _ERR)
    lib.qs_mount_default_params(mount, kind)
    if lib.qs_plant_init(plant, veh, mount, 1e-3, err, _ERR) != 0:
        raise RuntimeError(f"qs_plant_init: {ffi.string(err).decode()}")
    return plant


def hover_scenario(duration_s: float, throttle: float, log_rate_hz: float = 10.0):
    """A tethered open-loop hover at 1 kHz: arm at 0 s, throttle at 0.1 s. Returns the scenario,
    the log, its numpy arrays and the commands (cffi objects that must stay alive together).

    The firmware has no attitude loop, so the paper's four different ESC ranges would flip the
    vehicle over; here all four get motor 1's, firmware and plant alike, so that it climbs
    straight to the end of the rope and hangs there level."""
    ffi, lib = _cffi()
    veh, fw = _vehicle(ffi, lib), lib.qz_vehicle_default_settings()
    for i in range(1, 4):
        veh.esc_start_duty_pct[i], veh.esc_full_duty_pct[i] = veh.esc_start_duty_pct[0], veh.esc_full_duty_pct[0]
        fw.esc.min_duty_pct[i], fw.esc.max_duty_pct[i] = fw.esc.min_duty_pct[0], fw.esc.max_duty_pct[0]
    fw.attitude.step_s = 1e-3  # one RK4 step per tick, not the paper's 0.1 s
    # Armed at 0 s: only the link and low-throttle checks, as in the tests whose subject is not
    # arming (the others wait for the estimate to converge, 6 s; docs/safety.md).
    fw.supervisor.arm_checks = (1 << lib.QZ_CHECK_LINK) | (1 << lib.QZ_CHECK_THROTTLE_LOW)
    sc = ffi.new("QsScenario *")
    sc.plant = _plant(ffi, lib, veh, lib.QS_MOUNT_TETHER)[0]
    lib.qs_imu_default_params(ffi.addressof(sc[0], "imu"))
    sc.firmware, sc.seed = fw, 1
    sc.firmware_rate_hz, sc.duration_s, sc.log_rate_hz = 1000.0, duration_s, log_rate_hz
    cmds = ffi.new("QsCommand[]", 2)
    cmds[0].t_s, cmds[0].kind, cmds[0].value[0] = 0.0, lib.QS_CMD_ARM, 1.0
    cmds[1].t_s, cmds[1].kind, cmds[1].value[0] = 0.1, lib.QS_CMD_THROTTLE, throttle
    sc.commands, sc.n_commands = cmds, 2
    rows = lib.qs_log_rows(sc)
    arrays = {"pos": np.zeros((rows, 3)), "q": np.zeros((rows, 4)), "motor_w": np.zeros((rows, 4))}
    log = ffi.new("QsLog *")
    log.capacity = rows
    for name, arr in arrays.items():
        setattr(log, name, ffi.cast("double *", ffi.from_buffer(arr)))
    return sc, log, arrays, cmds


def _run_once(duration_s, throttle):
    """(seconds, loop steps, thrust/weight, height m, largest tilt deg) of one timed qs_run."""
    ffi, lib = _cffi()
    sc, log, arrays, _keep = hover_scenario(duration_s, throttle)
    err, z0 = ffi.new("char[]", _ERR), sc.plant.s.pos_ned_m[2]
    start = time.perf_counter()
    status = lib.qs_run(sc, log, err, _ERR)
    elapsed = time.perf_counter() - start
    if status != 0:
        raise RuntimeError(f"qs_run: {ffi.string(err).decode()}")
    veh, half, q = sc.plant.vehicle, slice(log.count // 2, log.count), arrays["q"][:log.count]
    thrust = veh.kf_n_s2 * (arrays["motor_w"][half] ** 2).sum(axis=1)
    tw = float(thrust.mean() / (veh.mass_kg * veh.gravity_mps2))
    # The tilt from R[2][2] = 1 - 2 (x^2 + y^2): the cosine of the angle between the z axes.
    tilt = float(np.degrees(np.arccos(np.clip(1 - 2 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1, 1))).max())
    return elapsed, int(round(duration_s * sc.firmware_rate_hz)), tw, float(z0 - arrays["pos"][half, 2].mean()), tilt


def hover_throttle(thrust_over_weight: float = 1.05, tol: float = 1e-3) -> float:
    """The throttle whose thrust is this multiple of the weight (a little over 1 keeps the rope
    taut), by bisection on 2 s runs."""
    lo, hi = 0.0, 1.0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _run_once(2.0, mid)[2] < thrust_over_weight else (lo, mid)
    return 0.5 * (lo + hi)


def loop_speed(duration_s: float = 60.0, repeats: int = 3) -> LoopSpeed:
    throttle = hover_throttle()
    best, steps, tw, height, tilt = min(_run_once(duration_s, throttle) for _ in range(repeats))
    return LoopSpeed("tether", throttle, tw, height, tilt, steps, best, steps / best, duration_s / best)


def quetzal_trajectory(w_seq: np.ndarray, step_s: float, altitude_m: float = 1000.0):
    """Our plant, free mount, drag off, RotorPy's gravity, high enough that the ground never
    acts, under a rotor-speed sequence: (n+1, 3) position NED and (n+1, 4) attitude."""
    ffi, lib = _cffi()
    veh = _vehicle(ffi, lib)
    veh.drag_linear_n_per_mps = veh.drag_angular_nm_per_rads = 0.0
    veh.gravity_mps2 = GRAVITY
    # Rotor speed is an RK4 state lagging toward the ESC's target; with these time constants a
    # step moves it by 1e-15 of itself, so the speeds written before each step are the speeds
    # it flies with, and the ESC and battery drop out.
    veh.tau_up_s = veh.tau_down_s = MOTOR_LAG_OFF_S
    plant = _plant(ffi, lib, veh, lib.QS_MOUNT_FREE)
    plant.s.pos_ned_m[2], plant.s.on_ground = -altitude_m, False
    pos, q = np.empty((len(w_seq) + 1, 3)), np.empty((len(w_seq) + 1, 4))
    pos[0], q[0] = list(plant.s.pos_ned_m), list(plant.s.q)
    for k, w in enumerate(w_seq):
        for i in range(4):
            plant.s.motor_w_rad_s[i] = float(w[i])
        lib.qs_plant_step(plant, step_s)
        pos[k + 1], q[k + 1] = list(plant.s.pos_ned_m), list(plant.s.q)
    return pos, q
