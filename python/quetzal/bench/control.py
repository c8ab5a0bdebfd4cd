"""``quetzal bench control``: the closed loop in the lockstep simulator, against issue 7's targets.

Every case is one ``qs_run`` of the real vehicle tick at 1 kHz with the paper's gyros calibrated
((1.10)-(1.12), as after the rate-table calibration) and the simulator's default sensor noise:

* steps: on the gimbal stand, STABILIZED at a collective of 0.35, a 10 deg roll (then pitch) stick
  step; metrics from the *true* attitude change relative to the trim (its mean over the 0.5 s
  before the step), so an estimator offset is not counted as a control error: rise time 10-90 %,
  overshoot, 2 % settling (the last time outside +-2 % of the step), steady-state error (mean of
  the last 0.5 s), of the ensemble average of SEEDS seeded runs (the standard way to see a step
  response through noise), with the runs' spread about that average over the last 2 s beside it;
* impulse: a 0.05 N*m roll torque for 0.1 s while holding level; the time until the attitude is back
  within 2 deg of the trim and stays there;
* hover: free flight on a 1 m tether (slack in hover), STABILIZED at hover throttle; tilt RMS over
  the last 10 s, with the accelerometer as the firmware assumes it (uncalibrated), after
  ``quetzal calibrate acc`` on six simulated rest positions (the same simulated sensor), and after the
  firmware's board-level calibration (``level_rad`` from LEVEL_REST_S still on the ground).
Each is run per ESC output (the paper's 50 Hz PWM, 400 Hz PWM, OneShot125 once per tick); figures
for reading, never asserted. The steps are run with SEEDS noise seeds because the sensor noise alone
moves a single run by 0.1-0.17 deg (docs/control.md), about the 2 % band of a 10 deg step; the
impulse and the hover are one seeded run each.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["run", "format_result", "ControlBench", "step_metrics"]

TARGETS = {"rise_s": 0.15, "overshoot_pct": 10.0, "settle_s": 0.4, "ss_error_deg": 0.3, "impulse_recover_s": 0.5,
           "hover_rms_deg": 1.0}
ESC_CASES = {"PWM 50 Hz (paper)": {"protocol": "pwm", "rate_hz": 50.0}, "PWM 400 Hz": {"protocol": "pwm400"},
             "OneShot125, 1 kHz": {"protocol": "oneshot125"}}
STEP_DEG = 10.0
LEVEL_REST_S = 20.0  # still before the level calibration: the rest bias estimate has settled (docs/calibration.md)
T_ARM, T_THROTTLE, T_STEP, T_END = 7.0, 7.2, 10.0, 13.0
PAPER_GYRO = {"m": [0.64, 0.63, 0.627], "b": [0.273, -0.090, 9.045]}
SEEDS = (11, 12, 13, 14, 15)


@dataclass(frozen=True)
class Step:
    esc: str
    axis: str
    rise_s: float
    overshoot_pct: float
    settle_s: float
    ss_error_deg: float
    spread_deg: float          # RMS of the runs about their average, last 2 s: the estimator's wander
    runs: int


@dataclass(frozen=True)
class Impulse:
    esc: str
    peak_deg: float
    recover_s: float


@dataclass(frozen=True)
class Hover:
    esc: str
    tilt_rms_deg: float        # true tilt, RMS
    tilt_max_deg: float
    tilt_wobble_deg: float     # RMS of the true roll and pitch about their means: the control part
    estimate_rms_deg: float    # the firmware's own tilt estimate, RMS: what the loop holds level
    height_m: float


@dataclass(frozen=True)
class Drain:
    esc: str
    compensated: bool          # BAT_V_REF on (the default) or 0
    vbat_start_v: float        # the pack at the start and the end of the hover window
    vbat_end_v: float
    thrust_kept: float         # rotor thrust (sum of w^2, F = kF w^2) over the window's last 2 s / first 2 s
    height_start_m: float      # mean height over the window's first and last 2 s
    height_end_m: float
    tilt_rms_deg: float


@dataclass(frozen=True)
class ControlBench:
    steps: tuple
    impulses: tuple
    hovers: tuple
    drains: tuple
    targets: dict


def _scenario(esc: dict, script: list, mount: dict, duration_s: float, throttle: float = 0.35, acc: dict | None = None,
              seed: int = 11, airframe: dict | None = None, firmware: dict | None = None, log_rate_hz: float = 1000.0,
              fly: bool = True):
    from quetzal.sim.scenario import parse_scenario

    base = [{"t_s": 0.5, "cmd": "mode", "mode": "stabilized"}, {"t_s": T_ARM, "cmd": "arm"},
            {"t_s": T_THROTTLE, "cmd": "throttle", "value": throttle}] if fly else []
    return parse_scenario({
        "scenario": {"name": "bench-control", "duration_s": duration_s, "seed": seed, "log_rate_hz": log_rate_hz},
        "airframe": {"esc_start_duty_pct": 5.2, "esc_full_duty_pct": 7.6, **(airframe or {})},
        "mount": mount,
        "firmware": {"rate_hz": 1000.0, "esc": {**esc, "min_duty_pct": [5.4] * 4, "max_duty_pct": [7.6] * 4},
                     "gyro": PAPER_GYRO, **({"acc": acc} if acc else {}), **(firmware or {})},
        "script": base + script})


def _roll_pitch_deg(q: np.ndarray) -> np.ndarray:
    """(N, 2) roll and pitch, 3-2-1 order, deg, from body-to-NED [w, x, y, z]."""
    w, x, y, z = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    return np.degrees(np.stack([roll, pitch], axis=1))


def _response(t: np.ndarray, y: np.ndarray, t_step: float, size: float) -> tuple[np.ndarray, np.ndarray]:
    """(time since the step, y's change from its trim as a fraction of the step); the trim is y's mean over
    the 0.5 s before t_step (one sample's noise would move the 2 % band)."""
    before, after = (t >= t_step - 0.5) & (t < t_step), t >= t_step
    trim = float(np.mean(y[before])) if np.any(before) else float(y[after][0])
    return t[after] - t_step, (y[after] - trim) / size


def step_metrics(t: np.ndarray, y: np.ndarray, t_step: float, size: float) -> tuple[float, float, float, float]:
    """(rise 10-90 % s, overshoot %, 2 % settling s, steady-state error) of y's step response."""
    return _metrics(*_response(t, y, t_step, size), size)


def _metrics(tt: np.ndarray, dy: np.ndarray, size: float) -> tuple[float, float, float, float]:
    rise = tt[np.argmax(dy >= 0.9)] - tt[np.argmax(dy >= 0.1)] if np.any(dy >= 0.9) else float("inf")
    overshoot = max(0.0, float(dy.max()) - 1.0) * 100.0
    outside = np.nonzero(np.abs(dy - 1.0) > 0.02)[0]
    settle = float(tt[outside[-1]]) if len(outside) and outside[-1] + 1 < len(tt) else (
        float("inf") if len(outside) else 0.0)
    final = tt >= tt[-1] - 0.5
    return float(rise), overshoot, settle, float(abs(np.mean(dy[final]) - 1.0) * abs(size))


def steps(esc_name: str, esc: dict) -> list[Step]:
    from quetzal import sim

    out = []
    for axis, stick in (("roll", [STEP_DEG / 30.0, 0.0, 0.0]), ("pitch", [0.0, STEP_DEG / 30.0, 0.0])):
        runs = []
        for seed in SEEDS:  # the same script and tick times: the runs share one time base
            log = sim.run(_scenario(esc, [{"t_s": T_STEP, "cmd": "sticks", "value": stick}],
                                    {"kind": "gimbal", "roll_limit_deg": 30.0, "pitch_limit_deg": 30.0}, T_END,
                                    seed=seed))
            y = _roll_pitch_deg(np.asarray(log.q))[:, 0 if axis == "roll" else 1]
            tt, dy = _response(np.asarray(log.t), y, T_STEP, STEP_DEG)
            runs.append(dy)
        dys = np.asarray(runs)
        mean = dys.mean(axis=0)
        late = tt >= tt[-1] - 2.0
        spread = float(np.sqrt(np.mean((dys[:, late] - mean[late]) ** 2)) * STEP_DEG)
        out.append(Step(esc_name, axis, *_metrics(tt, mean, STEP_DEG), spread, len(SEEDS)))
    return out


def impulse(esc_name: str, esc: dict) -> Impulse:
    from quetzal import sim

    log = sim.run(_scenario(esc, [{"t_s": T_STEP, "cmd": "torque", "value": [0.05, 0.0, 0.0], "duration_s": 0.1}],
                            {"kind": "gimbal", "roll_limit_deg": 30.0, "pitch_limit_deg": 30.0}, T_END))
    t, rp = np.asarray(log.t), _roll_pitch_deg(np.asarray(log.q))
    trim = rp[np.searchsorted(t, T_STEP)]
    err = np.hypot(*(rp - trim).T)
    after = t >= T_STEP
    outside = np.nonzero(after & (err > 2.0))[0]
    recover = float(t[outside[-1]] - T_STEP) if len(outside) else 0.0
    return Impulse(esc_name, float(err[after].max()), recover)


def acc_calibration() -> dict:
    """[firmware.acc] from `quetzal calibrate acc`'s fit of six 10 s rest positions on the simulated rate
    table (axes x, -x, y, -y, z, -z: the accelerometer six-position calibration of docs/calibration.md),
    the same simulated sensor as the hover's (its errors are parameters, not drawn per seed)."""
    from quetzal import sim
    from quetzal.calib import acc, acc_io, params
    from quetzal.sim.scenario import parse_scenario

    records = []
    for axis in ("x", "-x", "y", "-y", "z", "-z"):
        sc = parse_scenario({"scenario": {"name": f"acc-{axis}", "duration_s": 10.0, "seed": 11},
                             "mount": {"kind": "rate_table", "table_axis_body": axis,
                                       "profile": [{"t_s": 0.0, "rate_dps": 0.0}]},
                             "firmware": {"rate_hz": 400.0}})
        records.append(acc_io.record_from_sim(sim.run(sc), sc, axis))
    cal = acc.calibrate(records, "full")
    matrix, bias = params.acc_in_readings(acc_io.calibration_document(cal, records), params.default_acc_chain())
    return {"cal_matrix": [list(map(float, row)) for row in matrix], "cal_bias": [float(b) for b in bias]}


def level_offsets(sc, log) -> tuple[float, float]:
    """The firmware's own level calibration (qz_vehicle_level_offsets) at the end of a rest run: the run's
    logged ADC counts (every tick: log_rate_hz = the firmware rate) replayed through a fresh QzVehicle with the
    scenario's settings, which is the lockstep run's firmware state, then the offsets in rad (roll, pitch)."""
    from quetzal.core import ffi, lib
    from quetzal.sim import structs

    v, out, inp = ffi.new("QzVehicle *"), ffi.new("QzVehicleOutputs *"), ffi.new("QzVehicleInputs *")
    if lib.qz_vehicle_init(v, ffi.new("QzVehicleSettings *", structs.firmware_settings(sc))) != lib.QZ_OK:
        raise RuntimeError("level calibration: the firmware refuses the scenario's settings")
    inp.link_ok, inp.battery_v = True, float("nan")
    for t_us, gyro, acc in zip(np.rint(np.asarray(log.t) * 1e6).astype(np.uint64), np.asarray(log.gyro_raw),
                               np.asarray(log.acc_raw)):
        inp.time_us, inp.gyro_counts, inp.acc_counts = int(t_us), gyro.tolist(), acc.tolist()
        lib.qz_step(v, inp, out)
    off = ffi.new("float[2]")
    if lib.qz_vehicle_level_offsets(v, off) != lib.QZ_OK:
        raise RuntimeError("level calibration refused: the estimator is not settled at rest")
    return float(off[0]), float(off[1])


def level_calibration(esc: dict, rest_s: float = LEVEL_REST_S) -> list[float]:
    """[firmware] level_rad: the vehicle still on the ground under its tether for rest_s, then the level
    calibration, as `PREFLIGHT_CALIBRATION` param5 = 2 runs it (docs/calibration.md, "Board level")."""
    from quetzal import sim

    sc = _scenario(esc, [], {"kind": "tether", "tether_length_m": 1.0}, rest_s, fly=False)
    return list(level_offsets(sc, sim.run(sc)))


def hover(esc_name: str, esc: dict, acc: dict | None = None, level_rad: list | None = None) -> Hover:
    from quetzal import sim

    log = sim.run(_scenario(esc, [], {"kind": "tether", "tether_length_m": 1.0}, 30.0, throttle=0.30, acc=acc,
                            firmware={"level_rad": level_rad} if level_rad is not None else None))
    t, q = np.asarray(log.t), np.asarray(log.q)
    last = t >= t[-1] - 10.0
    def tilt(qq):
        return np.degrees(np.arccos(np.clip(1 - 2 * (qq[:, 1] ** 2 + qq[:, 2] ** 2), -1.0, 1.0)))

    true = tilt(q)
    rp = _roll_pitch_deg(q)[last]
    wobble = float(np.sqrt(np.mean(np.sum((rp - rp.mean(axis=0)) ** 2, axis=1))))
    est = tilt(np.asarray(log.q_est))
    return Hover(esc_name, float(np.sqrt(np.mean(true[last] ** 2))), float(true[last].max()), wobble,
                 float(np.sqrt(np.mean(est[last] ** 2))), float(-np.asarray(log.pos)[last, 2].mean()))


# A 50 mAh pack sags from about 12.3 V to 11.1 V in 40 s of hover: the whole drain of a flight,
# fast. The tether is long enough (3 m) that the vehicle hovers free of it.
DRAIN_AH, DRAIN_S, DRAIN_WINDOW = (0.05, 40.0, (12.0, 40.0))


def drain(esc_name: str, esc: dict, acc: dict | None, compensated: bool) -> Drain:
    from quetzal import sim

    log = sim.run(_scenario(esc, [], {"kind": "tether", "tether_length_m": 3.0}, DRAIN_S, throttle=0.30, acc=acc,
                            airframe={"capacity_ah": DRAIN_AH},
                            firmware=None if compensated else {"battery_ref_v": 0.0}, log_rate_hz=100.0))
    t, h, v = np.asarray(log.t), -np.asarray(log.pos)[:, 2], np.asarray(log.vbat)
    w2 = (np.asarray(log.motor_w) ** 2).sum(axis=1)
    w0, w1 = DRAIN_WINDOW
    first, last, window = (t >= w0) & (t < w0 + 2), (t >= w1 - 2), (t >= w0)
    q = np.asarray(log.q)[window]
    tilt = np.degrees(np.arccos(np.clip(1 - 2 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1.0, 1.0)))
    return Drain(esc_name, compensated, float(v[first].mean()), float(v[last].mean()),
                 float(w2[last].mean() / w2[first].mean()), float(h[first].mean()), float(h[last].mean()),
                 float(np.sqrt(np.mean(tilt ** 2))))


def run() -> ControlBench:
    st, im, ho = [], [], []
    for name, esc in ESC_CASES.items():
        st += steps(name, esc)
        im.append(impulse(name, esc))
        ho.append(hover(name, esc))
    acc = acc_calibration()
    for name, esc in ESC_CASES.items():
        ho.append(hover(f"{name}, acc calibrated", esc, acc))
    for name, esc in ESC_CASES.items():
        ho.append(hover(f"{name}, level calibrated", esc, level_rad=level_calibration(esc)))
    name = "PWM 400 Hz"
    dr = [drain(name, ESC_CASES[name], acc, c) for c in (True, False)]
    return ControlBench(tuple(st), tuple(im), tuple(ho), tuple(dr), TARGETS)


def format_result(r: ControlBench, text_table) -> str:
    T = r.targets
    runs = r.steps[0].runs if r.steps else 0
    out = ["quetzal bench control: lockstep, gimbal stand, STABILIZED, 1 kHz firmware, 10 deg stick steps "
           f"(true attitude change from trim; the average response of {runs} seeded runs, and the runs' spread about "
           "it over the last 2 s)",
           text_table(["ESC output", "axis", "rise s", "overshoot %", "2 % settle s", "ss error deg", "runs' spread deg"],
                      [[s.esc, s.axis, f"{s.rise_s:.3f}", f"{s.overshoot_pct:.1f}", f"{s.settle_s:.3f}",
                        f"{s.ss_error_deg:.3f}", f"{s.spread_deg:.3f}"] for s in r.steps]
                      + [["target", "", f"<= {T['rise_s']}", f"<= {T['overshoot_pct']}", f"<= {T['settle_s']}",
                          f"<= {T['ss_error_deg']}", ""]]),
           "", "0.05 N*m roll torque for 0.1 s while holding level: back within 2 deg",
           text_table(["ESC output", "peak deg", "recovered after s"],
                      [[i.esc, f"{i.peak_deg:.2f}", f"{i.recover_s:.3f}"] for i in r.impulses]
                      + [["target", "", f"<= {T['impulse_recover_s']}"]]),
           "", "hover on a 1 m tether (last 10 s of 30); true tilt, its wobble about the mean, and the firmware's "
               "own estimate (the difference: the uncalibrated accelerometer's offset)",
           text_table(["ESC output", "tilt RMS deg", "tilt max deg", "wobble RMS deg", "estimate RMS deg", "height m"],
                      [[h.esc, f"{h.tilt_rms_deg:.2f}", f"{h.tilt_max_deg:.2f}", f"{h.tilt_wobble_deg:.2f}",
                        f"{h.estimate_rms_deg:.2f}", f"{h.height_m:.2f}"]
                       for h in r.hovers] + [["target", f"<= {T['hover_rms_deg']}", "", "", "", ""]]),
           "", f"hover as a {DRAIN_AH * 1000:.0f} mAh pack drains (STABILIZED at a fixed throttle, 3 m tether, "
               f"acc calibrated; {DRAIN_WINDOW[0]:.0f}-{DRAIN_WINDOW[1]:.0f} s): BAT_V_REF sag compensation on and off",
           text_table(["ESC output", "compensation", "pack V start", "pack V end", "thrust kept %", "height start m",
                       "height end m", "tilt RMS deg"],
                      [[d.esc, "on" if d.compensated else "off", f"{d.vbat_start_v:.2f}", f"{d.vbat_end_v:.2f}",
                        f"{100 * d.thrust_kept:.1f}", f"{d.height_start_m:.2f}", f"{d.height_end_m:.2f}",
                        f"{d.tilt_rms_deg:.2f}"] for d in r.drains])]
    return "\n".join(out)
