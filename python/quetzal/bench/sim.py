"""``quetzal bench sim``: the lockstep loop's speed, and the plant's dynamics against RotorPy.

Three parts, each run on its own so that one failing (RotorPy missing, say)
leaves the others' figures standing:

* speed: one ``qs_run`` of a tethered hover, a loop step being a 1 ms plant
  step + an IMU sample + a firmware tick at 1 kHz; best of ``repeats``;
* peer speed: RotorPy's ``Multirotor.step`` at 1 ms on the same airframe in
  hover, constant rotor-speed command, its default integrator;
* cross-check: one rotor-speed sequence into both plants (drag off, rotor
  speeds held over each step so neither motor model acts), and the position
  and attitude divergence after it.

Frames (docs/benchmarks.md): RotorPy's world and body have z up and scalar-last
quaternions. F = diag(1, -1, -1) takes NED to NWU and FRD to FLU; it is a half
turn about x, so RotorPy's quaternion is ours with y and z negated, stored
[x, y, z, w]. Timings are for reading, never asserted.
"""

from __future__ import annotations

import math
import platform
import time
from dataclasses import dataclass

import numpy as np

TARGET_STEPS_PER_S = 2_000_000
FLIP = np.array([1.0, -1.0, -1.0])  # F, component-wise: NED <-> NWU, FRD <-> FLU
GRAVITY = 9.81                       # hard-coded in RotorPy's Multirotor; our plant is set to it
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


@dataclass(frozen=True)
class SimBench:
    machine: str
    versions: str
    repeats: int
    target_steps_per_s: int
    quetzal: LoopSpeed | None
    rotorpy: PeerSpeed | None
    ratio: float | None             # quetzal steps/s over RotorPy's
    crosscheck: CrossCheck | None
    notes: tuple[str, ...]          # one line per part that could not run


# ---- pure helpers: frames, rotor geometry, divergence ---------------------------------------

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


# ---- our side: the C plant and the lockstep runner ------------------------------------------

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


# ---- RotorPy --------------------------------------------------------------------------------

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


# ---- the whole bench ------------------------------------------------------------------------

def machine() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            model = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), "")
    except OSError:
        model = ""
    return f"{model or platform.processor() or platform.machine()}, {platform.system()} {platform.release()}"


def _versions() -> str:
    from importlib import metadata

    try:
        peer = f"rotorpy {metadata.version('rotorpy')}"
    except metadata.PackageNotFoundError:
        peer = "rotorpy not installed"
    return f"python {platform.python_version()}, numpy {np.__version__}, {peer}"


def _attempt(label, notes, fn, *args):
    try:
        return fn(*args)
    except Exception as exc:  # one part failing, whatever the cause, must not hide the others
        text = str(exc).strip().splitlines()
        notes.append(f"{label} failed: {type(exc).__name__}: {text[0] if text else ''}")
    return None


def run(duration_s: float = 60.0, repeats: int = 3, peer_seconds: float = 3.0,
        check_duration_s: float = 5.0) -> SimBench:
    notes: list[str] = []
    ours = _attempt("quetzal loop", notes, loop_speed, duration_s, repeats)
    peer = check = None
    try:
        import rotorpy.vehicles.multirotor  # noqa: F401
    except ImportError as exc:
        notes.append(f"rotorpy is not importable ({exc}): its speed and the cross-check are skipped "
                     "(pip install rotorpy)")
    else:
        peer = _attempt("rotorpy speed", notes, rotorpy_speed, peer_seconds)
        check = _attempt("cross-check", notes, cross_check, check_duration_s)
    ratio = ours.steps_per_s / peer.steps_per_s if ours and peer else None
    return SimBench(machine(), _versions(), repeats, TARGET_STEPS_PER_S, ours, peer, ratio, check, tuple(notes))


def format_result(r: SimBench, text_table) -> str:
    """Aligned plain-text tables of a :class:`SimBench`."""
    out = [f"quetzal bench sim on {r.machine}", f"  {r.versions}", "",
           "Loop speed, one core (a step: 1 ms of plant, one IMU sample, one firmware tick at 1 kHz)"]
    rows = []
    if r.quetzal:
        q = r.quetzal
        out.append(f"  quetzal: {q.mount} hover, throttle {q.throttle:.3f}, thrust/weight {q.thrust_over_weight:.3f}, "
                   f"{q.height_m:.2f} m up, tilt <= {q.max_tilt_deg:.1f} deg")
        met = "met" if q.steps_per_s >= r.target_steps_per_s else "NOT met"
        rows.append([f"quetzal qs_run, best of {r.repeats}", q.steps, f"{q.best_s:.4f}", f"{q.steps_per_s:.0f}",
                     f"{q.realtime_factor:.0f}x", f">= {r.target_steps_per_s} ({met})"])
    if r.rotorpy:
        p = r.rotorpy
        rows.append([f"rotorpy Multirotor.step, {p.integrator}", p.steps, f"{p.seconds:.4f}", f"{p.steps_per_s:.0f}",
                     f"{p.realtime_factor:.2f}x", "-"])
    if rows:
        out.append(text_table(["model", "steps", "seconds", "steps/s", "real time", "target"], rows))
    if r.ratio is not None:
        out.append(f"  quetzal / rotorpy: {r.ratio:.0f}x the steps per second")
    if r.crosscheck:
        c = r.crosscheck
        out += ["", f"Dynamics cross-check: the same rotor speeds for {c.duration_s:g} s in {c.step_s * 1e3:g} ms "
                f"steps, drag and motor lag off; rotorpy by {c.rotorpy_integrator}",
                text_table(["quantity", "at the end", "largest"], [
                    ["position divergence, m", f"{c.position_divergence_m:.2e}", f"{c.max_position_divergence_m:.2e}"],
                    ["attitude divergence, deg", f"{c.attitude_divergence_deg:.2e}",
                     f"{c.max_attitude_divergence_deg:.2e}"],
                    ["vehicle travel, m", f"{c.travel_m:.2f}", "-"],
                    ["vehicle rotation from the start, deg", "-", f"{c.max_rotation_deg:.1f}"]])]
    out += [""] * bool(r.notes) + [f"  note: {n}" for n in r.notes]
    return "\n".join(out)
