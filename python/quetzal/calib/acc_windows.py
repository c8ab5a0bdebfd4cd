"""An accelerometer log as arrays, and the still windows found in it.

A sample is still when, over the ``min_duration_s`` around it, every accelerometer axis (and
every gyro axis, when the log has them) stays within a standard deviation tolerance; a run of
still samples at least ``min_duration_s`` long, less a settling margin at each end, is a window.
Each window is averaged (mean, standard deviation, standard error of the mean).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["AccCalibrationError", "AccRecord", "Window", "find_windows", "RAW_UNITS", "DEFAULT_TOL"]

RAW_UNITS = ("counts", "m/s^2")
# Std tolerances by raw unit: a couple of counts dithers a 10-bit ADC; 0.2 m/s^2 is about 20 mg.
DEFAULT_TOL = {"counts": 2.0, "m/s^2": 0.2, "deg/s": 1.0}


class AccCalibrationError(ValueError):
    """Data that cannot be calibrated, or a bad setting: the message is one line naming the problem."""


@dataclass(frozen=True, eq=False)
class AccRecord:
    """One log: ``t`` (N,) s increasing; ``acc`` (N, 3) readings in ``raw_unit``; optional ``gyro``
    (N, 3) in ``gyro_unit``; optional ``ref_mps2`` (N, 3) the true specific force on the sensor axes
    (simulator logs); ``gravity_mps2`` the local gravity when the log knows it."""

    t: np.ndarray
    acc: np.ndarray
    raw_unit: str
    gyro: np.ndarray | None = None
    gyro_unit: str = "counts"
    ref_mps2: np.ndarray | None = None
    gravity_mps2: float | None = None
    source: str = "log"

    def __post_init__(self):
        n = len(self.t)
        if self.raw_unit not in RAW_UNITS:
            raise AccCalibrationError(f"{self.source}: raw unit must be one of {', '.join(RAW_UNITS)}")
        for name in ("acc", "gyro", "ref_mps2"):
            arr = getattr(self, name)
            if arr is None:
                continue
            arr = np.asarray(arr, float)
            if arr.shape != (n, 3):
                raise AccCalibrationError(f"{self.source}: {name} has shape {arr.shape}, expected ({n}, 3)")
            if not np.all(np.isfinite(arr)):
                k = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
                raise AccCalibrationError(f"{self.source}: {name} is not finite at sample {k}")
        if n < 2 or not np.all(np.diff(self.t) > 0):
            raise AccCalibrationError(f"{self.source}: time must increase over at least 2 samples")

    @property
    def sample_rate_hz(self) -> float:
        """1 / the median sample interval.

        Returns
        -------
        float
            1 / the median of ``diff(t)``, Hz (robust to the odd dropped or doubled sample).
        """
        return float(1.0 / np.median(np.diff(self.t)))


@dataclass(frozen=True, eq=False)
class Window:
    source: str
    t_start_s: float
    t_end_s: float
    samples: int
    raw_mean: np.ndarray
    raw_std: np.ndarray
    raw_sem: np.ndarray
    ref_mps2: np.ndarray | None


def _moving_std(x: np.ndarray, w: int) -> np.ndarray:
    """Std over the w samples centred on each sample (shorter at the ends), per column."""
    c1 = np.vstack([np.zeros((1, x.shape[1])), np.cumsum(x - x.mean(axis=0), axis=0)])
    c2 = np.vstack([np.zeros((1, x.shape[1])), np.cumsum((x - x.mean(axis=0)) ** 2, axis=0)])
    i = np.arange(len(x))
    lo, hi = np.clip(i - w // 2, 0, len(x)), np.clip(i - w // 2 + w, 0, len(x))
    cnt = (hi - lo)[:, None]
    mean = (c1[hi] - c1[lo]) / cnt
    return np.sqrt(np.clip((c2[hi] - c2[lo]) / cnt - mean ** 2, 0.0, None))


def find_windows(rec: AccRecord, min_duration_s: float = 1.0, acc_tol: float | None = None,
                 gyro_tol: float | None = None, settle_s: float = 0.2) -> list[Window]:
    """The still windows of ``rec`` (see the module docstring).

    Parameters
    ----------
    rec : AccRecord
        The log: time (N,) s, readings (N, 3) and optionally gyro (N, 3).
    min_duration_s : float, optional
        Shortest window, s.
    acc_tol : float, optional
        Largest moving standard deviation of the readings, raw units; a default per unit when None.
    gyro_tol : float, optional
        The same for the gyro, in its unit; a default per unit when None.
    settle_s : float, optional
        Margin cut from each end of a still stretch, s.

    Returns
    -------
    list of Window
        Time span (s), sample count, mean, standard deviation and standard error (raw units, (3,))
        and mean reference (m/s^2) of each window.

    Raises
    ------
    AccCalibrationError
        For a non-positive duration or negative margin.
    """
    if not (min_duration_s > 0 and settle_s >= 0):
        raise AccCalibrationError("the window duration must be positive and the settling margin not negative")
    acc_tol = DEFAULT_TOL[rec.raw_unit] if acc_tol is None else acc_tol
    dt = float(np.median(np.diff(rec.t)))
    w = max(2, int(round(min_duration_s / dt)))
    if len(rec.t) < w:
        return []
    still = np.all(_moving_std(np.asarray(rec.acc, float), w) <= acc_tol, axis=1)
    if rec.gyro is not None:
        tol = DEFAULT_TOL.get(rec.gyro_unit, 2.0) if gyro_tol is None else gyro_tol
        still &= np.all(_moving_std(np.asarray(rec.gyro, float), w) <= tol, axis=1)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(int), [0]])))
    out = []
    margin = int(round(settle_s / dt))
    for a, b in zip(edges[::2], edges[1::2]):
        a, b = a + margin, b - margin
        if b - a < w or rec.t[b - 1] - rec.t[a] < min_duration_s - 1.5 * dt:
            continue
        seg = np.asarray(rec.acc[a:b], float)
        std = seg.std(axis=0, ddof=1)
        ref = None if rec.ref_mps2 is None else np.asarray(rec.ref_mps2[a:b], float).mean(axis=0)
        out.append(Window(rec.source, float(rec.t[a]), float(rec.t[b - 1]), b - a, seg.mean(axis=0), std,
                          std / math.sqrt(b - a), ref))
    return out
