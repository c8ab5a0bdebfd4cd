"""The cases of ``quetzal bench control`` (see control.py): one ``qs_run`` each, and their metrics.

The scenario every case shares (the vehicle tick at 1 kHz, the paper's calibrated gyros, the simulator's
default sensor noise), the step, impulse, hover and drain runs, and the step-response metrics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

STEP_DEG = 10.0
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
