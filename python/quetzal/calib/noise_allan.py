"""The overlapping Allan deviation of one sensor axis and its chi^2 confidence interval.

Pure functions on numpy arrays: a rate signal (N,) sampled at ``f_s``, in SI units, gives
sigma(tau) at log-spaced cluster times with the equivalent degrees of freedom of each point
(IEEE Std 952 / 1554; Riley, NIST SP 1065). :mod:`quetzal.calib.noise_terms` reads the noise
terms off it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

ONE_SIGMA = math.erf(1.0 / math.sqrt(2.0))  # 0.6827: the default confidence level
MIN_SAMPLES = 100


class NoiseInputError(ValueError):
    """Data that cannot be analysed (too short, not finite, bad rate); the message is one line."""


@dataclass(frozen=True)
class AllanDeviation:
    """The overlapping Allan deviation of one axis at log-spaced cluster times (all arrays (n,)).

    ``adev``, ``low`` and ``high`` are in the input's unit; [low, high] is the two-sided chi^2
    interval at ``confidence`` for ``edf`` equivalent degrees of freedom, computed for the noise
    type that ``slope`` indicates at each point: d ln sigma / d ln tau over five neighbours, made
    non-decreasing in tau as it is for any sum of independent power-law noises.
    """

    tau: np.ndarray
    m: np.ndarray
    adev: np.ndarray
    low: np.ndarray
    high: np.ndarray
    edf: np.ndarray
    slope: np.ndarray
    confidence: float
    sample_rate_hz: float
    samples: int


def cluster_sizes(samples: int, points_per_decade: int = 10, max_fraction: float = 0.2) -> np.ndarray:
    """Averaging factors m (tau = m / f_s), log-spaced from 1 to ``max_fraction`` of the samples, (n,) int.

    Parameters
    ----------
    samples : int
        Number of samples in the log, at least MIN_SAMPLES.
    points_per_decade : int, optional
        Density of the grid.
    max_fraction : float, optional
        Longest cluster as a fraction of the log, in (0, 0.5].

    Returns
    -------
    numpy.ndarray of int64, shape (n,)
        Distinct averaging factors m, ascending.
    """
    if samples < MIN_SAMPLES:
        raise NoiseInputError(f"{samples} samples are too few for an Allan deviation (need {MIN_SAMPLES})")
    if not 0.0 < max_fraction <= 0.5:
        raise NoiseInputError(f"the longest cluster must be in (0, 0.5] of the log, got {max_fraction:g}")
    top = max(2, int(samples * max_fraction))
    grid = np.logspace(0.0, math.log10(top), max(2, round(points_per_decade * math.log10(top))) + 1)
    return np.unique(np.round(grid).astype(np.int64))


def overlapping_adev(rate: np.ndarray, sample_rate_hz: float, m: np.ndarray) -> np.ndarray:
    """Overlapping Allan deviation of rate samples (N,) for averaging factors m (n,), same unit as rate.

    sigma^2(m tau0) = sum_i (x[i+2m] - 2 x[i+m] + x[i])^2 / (2 (m tau0)^2 (N + 1 - 2m)) on the
    integrated signal x (angle for a gyro), whose cumulative sum makes each m cost O(N). The mean
    is taken out first: it cancels exactly, and x then stays small enough for float64.

    Parameters
    ----------
    rate : numpy.ndarray, shape (N,)
        Rate samples (rad/s for a gyro, m/s^2 for an accelerometer).
    sample_rate_hz : float
        Sample rate f_s, Hz (tau0 = 1 / f_s).
    m : numpy.ndarray of int, shape (n,)
        Averaging factors, each below N / 2.

    Returns
    -------
    numpy.ndarray, shape (n,)
        Allan deviation at tau = m tau0, in the unit of ``rate``.
    """
    y = np.asarray(rate, dtype=float)
    tau0 = 1.0 / sample_rate_hz
    x = np.concatenate(([0.0], np.cumsum(y - y.mean()))) * tau0
    out = np.empty(len(m))
    for k, mk in enumerate(np.asarray(m, dtype=np.int64)):
        d = x[2 * mk:] - 2.0 * x[mk:-mk] + x[:-2 * mk]
        out[k] = math.sqrt(float(d @ d) / (2.0 * (mk * tau0) ** 2 * len(d)))
    return out


def edf_oadev(n_phase: int, m, alpha) -> np.ndarray:
    """Equivalent degrees of freedom of the overlapping Allan variance (Riley, NIST SP 1065, Table 5).

    ``n_phase`` = rate samples + 1; ``alpha`` is the frequency-noise exponent: 2 white PM (slope -1),
    0 white FM (-1/2, white rate noise), -1 flicker FM (0), -2 random-walk FM (+1/2).

    Parameters
    ----------
    n_phase : int
        Number of phase (integrated) samples, rate samples + 1.
    m : array_like of int
        Averaging factors.
    alpha : array_like of int
        Noise exponent per factor (2, 0, -1 or -2); broadcast with ``m``.

    Returns
    -------
    numpy.ndarray
        Equivalent degrees of freedom, the broadcast shape of ``m`` and ``alpha``; NaN for another alpha.
    """
    n = float(n_phase)
    m, alpha = np.broadcast_arrays(np.asarray(m, float), np.asarray(alpha))
    white_pm = (n + 1.0) * (n - 2.0 * m) / (2.0 * (n - m))
    white_fm = (3.0 * (n - 1.0) / (2.0 * m) - 2.0 * (n - 2.0) / n) * 4.0 * m ** 2 / (4.0 * m ** 2 + 5.0)
    flicker_fm = np.where(m == 1, 2.0 * (n - 2.0) / (2.3 * n - 4.9), 5.0 * n ** 2 / (4.0 * m * (n + 3.0 * m)))
    rw_fm = (n - 2.0) / (m * (n - 3.0) ** 2) * ((n - 1.0) ** 2 - 3.0 * m * (n - 1.0) + 4.0 * m ** 2)
    return np.select([alpha == 2, alpha == 0, alpha == -1, alpha == -2], [white_pm, white_fm, flicker_fm, rw_fm],
                     np.nan)


def _local_slope(tau: np.ndarray, adev: np.ndarray, half_window: int = 2) -> np.ndarray:
    # A least-squares slope over a few neighbours: one-step differences at long tau are mostly noise.
    lt, ls = np.log(tau), np.log(adev)
    out = np.empty(len(tau))
    for i in range(len(tau)):
        j = slice(max(0, i - half_window), min(len(tau), i + half_window + 1))
        out[i] = np.polyfit(lt[j], ls[j], 1)[0] if j.stop - j.start >= 2 else 0.0
    return out


def _non_decreasing(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Weighted least-squares non-decreasing fit (pool adjacent violators)."""
    blocks = []  # [mean, weight, count]
    for v, w in zip(values, weights):
        blocks.append([float(v), float(w), 1])
        while len(blocks) > 1 and blocks[-2][0] > blocks[-1][0]:
            v2, w2, n2 = blocks.pop()
            v1, w1, n1 = blocks[-1]
            blocks[-1] = [(v1 * w1 + v2 * w2) / (w1 + w2), w1 + w2, n1 + n2]
    return np.concatenate([np.full(n, v) for v, _, n in blocks])


def allan_deviation(rate, sample_rate_hz: float, *, points_per_decade: int = 10, max_fraction: float = 0.2,
                    confidence: float = ONE_SIGMA) -> AllanDeviation:
    """The overlapping Allan deviation of ``rate`` (N,) with its confidence interval (see the class).

    Parameters
    ----------
    rate : array_like, shape (N,)
        One axis of rate samples (rad/s or m/s^2), finite.
    sample_rate_hz : float
        Sample rate, Hz.
    points_per_decade : int, optional
        Density of the tau grid.
    max_fraction : float, optional
        Longest cluster as a fraction of the log, in (0, 0.5].
    confidence : float, optional
        Confidence level of the interval, in (0, 1); one sigma by default.

    Returns
    -------
    AllanDeviation
        tau (n,) s, m (n,), the deviation and its interval bounds (n,) in the unit of ``rate``,
        the EDF and local slope (n,), the confidence, sample rate (Hz) and N.

    Raises
    ------
    NoiseInputError
        For a non-1-D or non-finite input, a bad rate or confidence, too few samples or a constant signal.
    """
    y = np.asarray(rate, dtype=float)
    if y.ndim != 1:
        raise NoiseInputError(f"expected one axis of samples, got an array of shape {y.shape}")
    if not np.all(np.isfinite(y)):
        raise NoiseInputError(f"sample {int(np.flatnonzero(~np.isfinite(y))[0])} is not a finite number")
    if not (math.isfinite(sample_rate_hz) and sample_rate_hz > 0.0):
        raise NoiseInputError(f"the sample rate must be a positive number of Hz, got {sample_rate_hz!r}")
    if not 0.0 < confidence < 1.0:
        raise NoiseInputError(f"the confidence level must be in (0, 1), got {confidence:g}")
    m = cluster_sizes(len(y), points_per_decade, max_fraction)
    adev = overlapping_adev(y, sample_rate_hz, m)
    if not np.all(adev > 0.0):
        raise NoiseInputError("the signal is constant: an Allan deviation needs noise to measure")
    tau = m / sample_rate_hz
    # The log-log slope of a sum of independent power-law noises can only grow with tau, so the
    # local slopes are made non-decreasing (weighted by a first, white-noise EDF): a few noisy
    # points at long tau then cannot open a spurious region of their own.
    raw = _local_slope(tau, adev)
    slope = _non_decreasing(raw, np.maximum(edf_oadev(len(y) + 1, m, 0), 1.0))
    alpha = np.select([slope < -0.75, slope < -0.25, slope < 0.25], [2, 0, -1], -2)
    edf = np.maximum(edf_oadev(len(y) + 1, m, alpha), 1.0)
    # chi^2 bounds of the variance; the deviation's are their square roots.
    tail = (1.0 - confidence) / 2.0
    low = adev * np.sqrt(edf / stats.chi2.ppf(1.0 - tail, edf))
    high = adev * np.sqrt(edf / stats.chi2.ppf(tail, edf))
    return AllanDeviation(tau, m, adev, low, high, edf, slope, confidence, float(sample_rate_hz), len(y))
