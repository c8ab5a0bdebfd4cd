"""BROAD trials and the attitude-error metrics of its paper, for ``quetzal bench attitude``.

Data: the Berlin Robust Orientation Estimation Assessment Dataset (BROAD), D. Laidig, M. Caruso,
A. Cereatti, T. Seel, "BROAD - A Benchmark for Robust Inertial Orientation Estimation", Data 6(7):72,
2021, doi:10.3390/data6070072; licence CC BY 4.0. Only its ``.mat`` format is read here (fields in
../shared/data/broad/README.md); no code of its repository is used.

Conventions: quaternions are Hamilton [w, x, y, z] and sensor-to-earth (they map sensor-frame
vectors into the earth frame). Every metric is taken in an earth frame with z vertical; BROAD's
reference ``opt_quat`` is sensor-to-ENU, and a body-to-NED estimate is brought to ENU with the fixed
half turn about (1, 1, 0)/sqrt(2) (:func:`ned_to_enu`). Errors follow the BROAD paper:
q_err = q_est * q_ref^-1, inclination 2 acos(sqrt(w^2 + z^2)), heading 2 atan(z / w).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

_S = math.sqrt(0.5)
# ENU <-> NED: swap x and y, flip z. A half turn is its own inverse (up to the sign of q).
ENU_NED = np.array([0.0, _S, _S, 0.0])
_FIELDS = ("imu_gyr", "imu_acc", "opt_quat", "sampling_rate", "movement")


class BroadError(ValueError):
    """A folder or file that is not usable BROAD data; the message is one line."""


@dataclass(frozen=True)
class Trial:
    name: str
    rate_hz: float
    gyr: np.ndarray       # (N, 3) rad/s, sensor axes, bias not removed
    acc: np.ndarray       # (N, 3) m/s^2 specific force (+g on the up axis at rest)
    quat: np.ndarray      # (N, 4) reference, sensor-to-ENU; NaN rows where markers were occluded
    movement: np.ndarray  # (N,) bool: the motion phase the metrics are taken over
    pos: np.ndarray | None = None  # (N, 3) reference position, m, earth frame (opt_pos; NaN when occluded)


@dataclass(frozen=True)
class Errors:
    inclination_rmse_deg: float
    heading_rmse_deg: float    # after removing heading_offset_deg
    heading_offset_deg: float  # circular mean of the heading error over the motion phase
    heading_drift_deg: float   # unwrapped heading error at the end of the motion phase minus at its start
    samples: int               # motion-phase samples with a reference (the ones averaged)


# ---- loading ---------------------------------------------------------------------------------

def find_trials(folder) -> list[Path]:
    """The ``.mat`` files in ``folder``, sorted by name; BroadError if there are none."""
    path = Path(folder)
    if not path.is_dir():
        raise BroadError(f"{str(folder)!r} is not a directory" if path.exists()
                         else f"no such directory: {str(folder)!r}")
    files = sorted(p for p in path.iterdir() if p.suffix.lower() == ".mat" and p.is_file())
    if not files:
        raise BroadError(f"no .mat files in {str(folder)!r} (expected BROAD trials, e.g. ../shared/data/broad)")
    return files


def load_trial(path) -> Trial:
    """One BROAD trial from its ``.mat`` file; BroadError for anything unreadable or malformed."""
    import scipy.io

    path = Path(path)
    try:
        d = scipy.io.loadmat(path)
    except Exception as exc:  # scipy raises a zoo of types for a bad file; all mean the same here
        detail = str(exc).strip().splitlines()
        why = detail[0] if detail else type(exc).__name__
        raise BroadError(f"{path.name}: not a readable MATLAB file ({why})") from None
    missing = [f for f in _FIELDS if f not in d]
    if missing:
        raise BroadError(f"{path.name}: not a BROAD trial, missing {', '.join(missing)}")
    try:
        rate = float(np.asarray(d["sampling_rate"], dtype=float).ravel()[0])
        gyr = np.asarray(d["imu_gyr"], dtype=float)
        acc = np.asarray(d["imu_acc"], dtype=float)
        quat = np.asarray(d["opt_quat"], dtype=float)
        movement = np.asarray(d["movement"]).ravel().astype(bool)
    except (TypeError, ValueError, IndexError):
        raise BroadError(f"{path.name}: a BROAD field is not numeric") from None
    n = len(gyr)
    shapes = {"imu_gyr": (gyr.shape, (n, 3)), "imu_acc": (acc.shape, (n, 3)), "opt_quat": (quat.shape, (n, 4)),
              "movement": (movement.shape, (n,))}
    for name, (got, want) in shapes.items():
        if got != want or n < 2:
            raise BroadError(f"{path.name}: {name} has shape {got}, expected {want} with N >= 2 samples")
    if not (math.isfinite(rate) and 1.0 <= rate <= 100_000.0):
        raise BroadError(f"{path.name}: sampling_rate {rate!r} Hz is not a plausible rate")
    if not (np.isfinite(gyr).all() and np.isfinite(acc).all()):
        raise BroadError(f"{path.name}: imu_gyr or imu_acc has non-finite samples")
    if not (movement & np.isfinite(quat).all(axis=1)).any():
        raise BroadError(f"{path.name}: no motion-phase sample has a reference quaternion")
    pos = None
    if "opt_pos" in d:  # optional: only the error budget uses it
        pos = np.asarray(d["opt_pos"], dtype=float)
        if pos.shape != (n, 3):
            raise BroadError(f"{path.name}: opt_pos has shape {pos.shape}, expected {(n, 3)}")
    return Trial(path.stem, rate, np.ascontiguousarray(gyr), np.ascontiguousarray(acc), quat, movement, pos)


# ---- quaternions -----------------------------------------------------------------------------

def qmul(a, b) -> np.ndarray:
    """Hamilton product a * b of [w, x, y, z] arrays (broadcasting)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def qconj(q) -> np.ndarray:
    return np.asarray(q, dtype=float) * np.array([1.0, -1.0, -1.0, -1.0])


def ned_to_enu(q_ned) -> np.ndarray:
    """Sensor-to-NED quaternions as sensor-to-ENU (the sensor frame is untouched)."""
    return qmul(ENU_NED, q_ned)


def wrap(angle):
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(angle) + math.pi) % (2 * math.pi) - math.pi


# ---- metrics ---------------------------------------------------------------------------------

def error_angles(q_est, q_ref) -> tuple[np.ndarray, np.ndarray]:
    """(inclination, heading) error in rad of each row; both quaternions sensor-to-earth, earth z vertical."""
    e = qmul(q_est, qconj(q_ref))
    e = e / np.linalg.norm(e, axis=-1, keepdims=True)
    w, z = e[..., 0], e[..., 3]
    inclination = 2.0 * np.arccos(np.clip(np.sqrt(w * w + z * z), 0.0, 1.0))
    # wrap(2 atan2(z, w)) is 2 atan(z / w), and keeps its value where w = 0.
    return inclination, wrap(2.0 * np.arctan2(z, w))


def circular_mean(angles) -> float:
    a = np.asarray(angles)
    return float(np.arctan2(np.sin(a).mean(), np.cos(a).mean()))


def errors(q_est, q_ref, movement) -> Errors:
    """BROAD's error metrics of an estimate over the motion phase; rows with a NaN are skipped."""
    q_est, q_ref = np.asarray(q_est, dtype=float), np.asarray(q_ref, dtype=float)
    use = np.asarray(movement, dtype=bool) & np.isfinite(q_ref).all(axis=1) & np.isfinite(q_est).all(axis=1)
    if not use.any():
        nan = float("nan")
        return Errors(nan, nan, nan, nan, 0)
    inc, head = error_angles(q_est[use], q_ref[use])
    offset = circular_mean(head)
    unwrapped = np.unwrap(head)  # consecutive valid samples: occlusion gaps are short against heading drift
    return Errors(inclination_rmse_deg=math.degrees(math.sqrt(np.mean(inc ** 2))),
                  heading_rmse_deg=math.degrees(math.sqrt(np.mean(wrap(head - offset) ** 2))),
                  heading_offset_deg=math.degrees(offset),
                  heading_drift_deg=math.degrees(unwrapped[-1] - unwrapped[0]), samples=int(use.sum()))


# ---- the sensor's delay against the reference ------------------------------------------------

def reference_rate(quat, rate_hz: float) -> np.ndarray:
    """|angular rate|, rad/s, from the reference by central differences; NaN where a neighbour is NaN.

    The rotation from row k-1 to row k+1 is conj(q[k-1]) * q[k+1]; its angle over 2/rate_hz is the
    rate at sample k, centred there so the difference itself adds no delay.
    """
    q = np.asarray(quat, dtype=float)
    out = np.full(len(q), np.nan)
    if len(q) < 3:
        return out
    d = qmul(qconj(q[:-2]), q[2:])
    angle = 2.0 * np.arctan2(np.linalg.norm(d[:, 1:], axis=1), np.abs(d[:, 0]))
    out[1:-1] = angle * rate_hz / 2.0
    return out


def measure_delay(gyr, quat, rate_hz: float, max_lag_s: float = 0.05) -> float:
    """How far, s, |gyro| lags the reference's rate magnitude (positive: the IMU is late).

    The lag maximising the Pearson correlation over the samples both have, searched over whole
    samples in +-max_lag_s and refined by a parabola through the peak and its neighbours.
    """
    g = np.linalg.norm(np.asarray(gyr, dtype=float), axis=1)
    r = reference_rate(quat, rate_hz)
    n, max_lag = len(g), max(1, int(round(max_lag_s * rate_hz)))
    lags = np.arange(-max_lag, max_lag + 1)
    corr = np.full(len(lags), np.nan)
    for i, lag in enumerate(lags):
        # gyro sample k + lag against reference sample k
        a, b = (g[lag:], r[:n - lag]) if lag >= 0 else (g[:n + lag], r[-lag:])
        ok = np.isfinite(b)
        if ok.sum() > 10:
            with np.errstate(invalid="ignore", divide="ignore"):  # a motionless log: NaN, handled below
                corr[i] = np.corrcoef(a[ok], b[ok])[0, 1]
    if not np.isfinite(corr).any():
        raise BroadError("too little motion or too few reference samples to measure the sensor delay")
    i = int(np.nanargmax(corr))
    frac = 0.0
    if 0 < i < len(lags) - 1 and np.isfinite(corr[i - 1 : i + 2]).all():
        c0, c1, c2 = corr[i - 1 : i + 2]
        denom = c0 - 2.0 * c1 + c2
        frac = 0.5 * (c0 - c2) / denom if denom < 0 else 0.0
    return float((lags[i] + frac) / rate_hz)


# ---- the paper's method at a lower rate ------------------------------------------------------

def block_means(x, rate_hz: float, out_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Means of ``x`` over consecutive 1/out_hz blocks (sample k at k/rate_hz belongs to block
    floor(k out_hz / rate_hz)); only complete blocks. Returns (means, index of each block's last sample)."""
    x = np.asarray(x, dtype=float)
    block = np.floor(np.arange(len(x)) * out_hz / rate_hz + 1e-9).astype(int)
    ends = np.flatnonzero(np.diff(block)) + 1  # first sample of each new block
    starts = np.concatenate([[0], ends])
    complete = len(ends)  # the last block may be cut short by the end of the log
    sums = np.add.reduceat(x, starts, axis=0)[:complete]
    counts = np.diff(np.concatenate([starts, [len(x)]]))[:complete]
    return sums / counts[:, None], ends[:complete] - 1


def hold(q_blocks, last_sample, n: int, initial) -> np.ndarray:
    """Zero-order hold onto n samples: sample k gets the attitude of the latest block whose last
    sample is <= k (``initial`` before the first one), as a loop at the lower rate would hold it."""
    idx = np.searchsorted(np.asarray(last_sample), np.arange(n), side="right") - 1
    table = np.vstack([np.asarray(initial, dtype=float)[None, :], np.asarray(q_blocks, dtype=float)])
    return table[idx + 1]
