"""An error budget for attitude estimation on BROAD trials: what limits the estimate, measured.

``quetzal bench attitude`` says how far each estimator is from the optical reference. This says why:
it runs Quetzal's estimator again with one error source at a time replaced by the reference's own
values, and ends with the reference compared with itself, shifted to the IMU's clock. None of these
runs is an estimator anyone could ship: each uses the reference, which a user does not have. They
bound what any IMU-only estimator can reach on the trial (docs/attitude-evaluation.md).

- The IMU's delay against the reference is measured for both sensors: the gyro from the rates'
  magnitudes (:func:`quetzal.bench.broad.measure_delay`), the accelerometer against the specific
  force that the reference's attitude and twice-differentiated position predict. Both sensors
  showing the same delay says it is the two recording systems' clocks, not a filter in one sensor.
- The gyro is fitted to the reference's rates over 0.1 s windows, ``gyr = A w_ref(t - delay) + b``:
  the singular values of A are its scale factors, free of any marker-to-sensor misalignment.

Data: BROAD, D. Laidig, M. Caruso, A. Cereatti, T. Seel, Data 6(7):72, 2021,
doi:10.3390/data6070072, CC BY 4.0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quetzal.bench import broad
from quetzal.calib.latency import latency_setting

WINDOW_S = 0.1      # the gyro fit's averaging window: beats the reference's differentiation noise
IDEAL_TAU_S = 6.0   # tau_acc with an ideal gyro: the general tune at rest, not rotation-adaptive
GRAVITY = 9.81      # the accelerometer delay only compares shapes, so the local value does not matter
POS_CUTOFF_HZ = 15.0

# (key, what the run changes). Every run scores the BROAD inclination RMSE over the motion phase.
ROWS = (
    ("shipped", "the general tune (the default) on the trial's IMU"),
    ("latency", "the same, latency_s set to the gyro's measured delay"),
    ("calibrated", "the same, the gyro corrected by its scale matrix and bias fitted to the reference"),
    ("ideal_gyro_late", "the reference's rates at the IMU's delay for a gyro; tau_acc 6 s"),
    ("ideal_gyro", "the reference's rates for a gyro, not delayed; tau_acc 6 s"),
    ("exact_late", "no estimator: the reference itself at the IMU's delay"),
)


@dataclass(frozen=True)
class TrialBudget:
    name: str
    gyro_delay_ms: float     # the gyro's rate against the reference's centred rate
    attitude_lag_ms: float   # ... less half a sample: how late the attitude integrated from it is
    acc_delay_ms: float      # the accelerometer against the reference's specific force
    gyro_scale: tuple        # singular values of the fitted A, largest first
    gyro_bias_dps: tuple     # the fitted b, deg/s
    inclination_rmse_deg: dict  # row key -> RMSE


@dataclass(frozen=True)
class Budget:
    data: str
    rows: tuple
    trials: tuple
    mean: dict


# ---- the reference's motion --------------------------------------------------------------------

def body_rates(quat, rate_hz: float) -> np.ndarray:
    """(N, 3) body rates, rad/s, from sensor-to-earth reference quaternions.

    Row k is the rotation from row k-1 to row k divided by the period: the mean rate over the
    interval that ends at sample k, which is what the estimator's integrator takes a gyro sample for,
    so these rates integrate back to the reference exactly. Row 0 and rows next to a NaN are NaN.
    """
    q = np.asarray(quat, dtype=float)
    out = np.full((len(q), 3), np.nan)
    d = broad.qmul(broad.qconj(q[:-1]), q[1:])
    d = d * np.where(d[:, :1] < 0.0, -1.0, 1.0)  # the short way round
    s = np.linalg.norm(d[:, 1:], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(s > 1e-12, 2.0 * np.arctan2(s, d[:, 0]) / s, 2.0)
    out[1:] = d[:, 1:] * (k * rate_hz)[:, None]
    return out


def delayed(x, samples: float) -> np.ndarray:
    """Rows of x (N, m) at sample k - samples, linearly interpolated; NaN spreads to its neighbours."""
    x = np.asarray(x, dtype=float)
    at = np.arange(len(x)) - samples
    i = np.clip(np.floor(at).astype(int), 0, len(x) - 2)
    f = np.clip(at - i, 0.0, 1.0)[:, None]
    return x[i] * (1.0 - f) + x[i + 1] * f


def reference_delayed(quat, rate_hz: float, delay_s: float) -> np.ndarray:
    """The reference attitude at t_k - delay_s, by slerp between its samples (NaN next to a gap)."""
    q = np.asarray(quat, dtype=float)
    rates = body_rates(q, rate_hz)
    ds = delay_s * rate_hz
    m = int(math.floor(ds))
    back = 1.0 - (ds - m)             # t_k - ds lies this fraction past sample k - m - 1
    k = np.arange(len(q))
    lo, hi = np.clip(k - m - 1, 0, len(q) - 1), np.clip(k - m, 0, len(q) - 1)
    v = rates[hi] * (back / rate_hz)  # rotation vector from sample lo onwards, body axes
    angle = np.linalg.norm(v, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        sk = np.where(angle > 1e-12, np.sin(angle / 2) / angle, 0.5)
    step = np.concatenate([np.cos(angle / 2)[:, None], v * sk[:, None]], axis=1)
    out = broad.qmul(q[lo], step)
    if m >= 0:
        out[: m + 1] = np.nan         # before the first sample
    else:
        out[len(q) + m:] = np.nan     # a lead: past the last one
    return out


# ---- delays and the gyro's calibration against the reference -----------------------------------

def _smooth(x, rate_hz: float) -> np.ndarray:
    from scipy import signal

    b, a = signal.butter(4, min(POS_CUTOFF_HZ, 0.4 * rate_hz), fs=rate_hz)
    return signal.filtfilt(b, a, x, axis=0)


def _best_lag(cost, max_lag: float, step: float = 0.05) -> float:
    """The lag, in samples, minimising cost(lag) on a grid of ``step`` samples within +-max_lag."""
    lags = np.arange(-max_lag, max_lag + step / 2, step)
    c = np.array([cost(float(lag)) for lag in lags])
    if not np.isfinite(c).any():
        raise broad.BroadError("too few reference samples to measure the sensor delay")
    return float(lags[int(np.nanargmin(c))])


def accelerometer_delay(trial: broad.Trial, max_lag_s: float = 0.02) -> float:
    """How far, s, the accelerometer lags the specific force the reference predicts (positive: late).

    The prediction is R_ref^T (p'' + g up), p the reference position, zero-phase smoothed at 15 Hz
    and differentiated twice; the accelerometer is smoothed by the same filter, so the smoothing
    shifts neither. The lag minimises the squared difference over the motion phase.
    """
    if trial.pos is None:
        raise broad.BroadError(f"{trial.name}: no opt_pos, so the accelerometer delay cannot be measured")
    ok = np.isfinite(trial.quat).all(axis=1) & np.isfinite(trial.pos).all(axis=1)
    if ok.sum() < 10:
        raise broad.BroadError(f"{trial.name}: too few reference samples to measure the accelerometer delay")
    k = np.arange(len(ok))
    pos = np.stack([np.interp(k, k[ok], trial.pos[ok, j]) for j in range(3)], axis=1)
    acc_earth = np.gradient(np.gradient(_smooth(pos, trial.rate_hz), axis=0), axis=0) * trial.rate_hz ** 2
    q = np.where(ok[:, None], trial.quat, [1.0, 0.0, 0.0, 0.0])
    f_earth = np.concatenate([np.zeros((len(q), 1)), acc_earth + [0.0, 0.0, GRAVITY]], axis=1)
    predicted = broad.qmul(broad.qmul(broad.qconj(q), f_earth), q)[:, 1:]
    measured = _smooth(trial.acc, trial.rate_hz)
    use = trial.movement & ok

    def cost(lag: float) -> float:  # the prediction delayed by lag samples against the accelerometer
        return float(((measured - delayed(predicted, lag))[use] ** 2).sum())

    return _best_lag(cost, max_lag_s * trial.rate_hz) / trial.rate_hz


def fit_gyro(trial: broad.Trial, delay_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, b): gyr = A w_ref(t - delay_s) + b by least squares over WINDOW_S window means.

    The reference's rates here are centred on their sample (the mean of the intervals before and
    after it), as :func:`quetzal.bench.broad.measure_delay`'s are, so they add no delay of their own."""
    fwd = body_rates(trial.quat, trial.rate_hz)
    centred = np.full_like(fwd, np.nan)
    centred[:-1] = 0.5 * (fwd[:-1] + fwd[1:])
    ref = delayed(centred, delay_s * trial.rate_hz)
    n = max(2, int(round(WINDOW_S * trial.rate_hz)))
    m = len(ref) // n * n
    g = trial.gyr[:m].reshape(-1, n, 3).mean(axis=1)
    r = ref[:m].reshape(-1, n, 3).mean(axis=1)
    use = np.isfinite(r).all(axis=1)
    if use.sum() < 12:
        raise broad.BroadError(f"{trial.name}: too few reference windows to fit the gyro")
    x = np.concatenate([r[use], np.ones((use.sum(), 1))], axis=1)
    coef, *_ = np.linalg.lstsq(x, g[use], rcond=None)
    return coef[:3].T, coef[3]


# ---- the runs ----------------------------------------------------------------------------------

def _rmse(q_ned_or_enu, trial: broad.Trial, enu: bool = False) -> float:
    q = q_ned_or_enu if enu else broad.ned_to_enu(q_ned_or_enu)
    return broad.errors(q, trial.quat, trial.movement).inclination_rmse_deg


def _estimate(gyr, trial: broad.Trial, **settings) -> float:
    from quetzal import attitude

    return _rmse(attitude.estimate(np.ascontiguousarray(gyr), trial.acc, trial.rate_hz, **settings), trial)


def trial_budget(trial: broad.Trial) -> TrialBudget:
    """Every row of ROWS for one trial, with the delays and the gyro fit they use."""
    gyro_delay = broad.measure_delay(trial.gyr, trial.quat, trial.rate_hz)
    # The integrator takes a gyro sample for the mean rate over the period it ends, so its attitude
    # lags the rate that sample is centred on by half a period less (as bench attitude's latency row).
    lag = gyro_delay - 0.5 / trial.rate_hz
    try:  # only reported: a trial without usable positions still has the rest of its budget
        acc_delay = accelerometer_delay(trial)
    except broad.BroadError:
        acc_delay = math.nan
    a, b = fit_gyro(trial, gyro_delay)
    calibrated = (trial.gyr - b) @ np.linalg.inv(a).T
    # The ideal gyro: the reference's own rates, and the calibrated gyro where markers were occluded.
    ideal = body_rates(trial.quat, trial.rate_hz)
    late = delayed(ideal, lag * trial.rate_hz)
    ideal, late = (np.where(np.isfinite(x).all(axis=1)[:, None], x, calibrated) for x in (ideal, late))
    fixed = {"tau_acc_s": IDEAL_TAU_S, "tau_rate_ref_rad_s": 0.0}
    rmse = {
        "shipped": _estimate(trial.gyr, trial),
        "latency": _estimate(trial.gyr, trial, latency_s=latency_setting(gyro_delay, trial.rate_hz)),
        "calibrated": _estimate(calibrated, trial),
        "ideal_gyro_late": _estimate(late, trial, **fixed),
        "ideal_gyro": _estimate(ideal, trial, **fixed),
        "exact_late": _rmse(reference_delayed(trial.quat, trial.rate_hz, lag), trial, enu=True),
    }
    return TrialBudget(trial.name, gyro_delay * 1e3, lag * 1e3, acc_delay * 1e3,
                       tuple(float(s) for s in np.linalg.svd(a, compute_uv=False)),
                       tuple(float(x) for x in np.degrees(b)), rmse)


def run(trials, data: str = "", progress=None) -> Budget:
    results = []
    for t in trials:
        if progress:
            progress(t.name)
        results.append(trial_budget(t))
    mean = {key: float(np.mean([r.inclination_rmse_deg[key] for r in results])) for key, _ in ROWS}
    return Budget(data, ROWS, tuple(results), mean)


def format_result(r: Budget, text_table) -> str:
    head = ["run"] + [t.name[:2] for t in r.trials] + ["mean", "worst"]
    rows = []
    for key, _what in r.rows:
        values = [t.inclination_rmse_deg[key] for t in r.trials]
        rows.append([key] + [f"{v:.3f}" for v in values] + [f"{r.mean[key]:.3f}", f"{max(values):.3f}"])
    lines = ["Attitude error budget: BROAD inclination RMSE (deg) over the motion phase, one error source",
             "at a time replaced by the reference's own values (none of these runs is a shippable estimator).",
             "", text_table(head, rows), ""]
    lines += [f"  {key:16s} {what}" for key, what in r.rows]
    lines += ["", text_table(["trial", "gyro rate delay (ms)", "its attitude lag (ms)", "acc delay (ms)",
                              "gyro scales (svd of A)", "gyro bias (deg/s)"],
                             [[t.name, f"{t.gyro_delay_ms:.2f}", f"{t.attitude_lag_ms:.2f}", f"{t.acc_delay_ms:.2f}",
                               " ".join(f"{s:.4f}" for s in t.gyro_scale),
                               " ".join(f"{x:+.3f}" for x in t.gyro_bias_dps)] for t in r.trials])]
    lines += ["", "Data: BROAD, Laidig et al., Data 6(7):72, 2021, doi:10.3390/data6070072, CC BY 4.0."]
    return "\n".join(lines)
