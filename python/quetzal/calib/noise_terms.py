"""The three noise terms of one axis, read off its Allan deviation (see :mod:`quetzal.calib.noise`):
white noise and random walk as fixed-slope lines, the bias instability at the curve's minimum."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import special

from quetzal.calib.noise_allan import AllanDeviation, NoiseInputError, allan_deviation

FLICKER_FACTOR = math.sqrt(2.0 * math.log(2.0) / math.pi)  # 0.664: sigma of flicker noise over B
# A point is on a term's line when its local slope is nearer that term's than any other's
# (-1/2 white, 0 flicker, +1/2 random walk): the same split that picks its noise type for the EDF.
SLOPE_TOLERANCE = 0.25
MIN_RUN = 3  # points on the line needed for a fit rather than a bound
MIN_SHARE = 0.25  # least share of the Allan variance left to a term once the others are taken out
# Point samples of a random walk add tau0^2 / (2 tau^2) to its relative Allan variance (50 % at
# m = 1, 0.5 % at m = 10), so its line is fitted from m = 10 on.
RW_MIN_M = 10


@dataclass(frozen=True)
class SlopeFit:
    """A line of fixed log-log slope through part of the curve, read at ``tau_ref``.

    ``kind`` is ``"fit"`` when a run of points (``points`` of them used, tau_min..tau_max, s) had the
    slope; [low, high] is then the interval of ``value`` at the curve's confidence level. It is
    ``"upper bound"`` when no run did: the term is then at most ``value``, the line through the upper
    confidence limit of the point where it would show most (noise terms add, so each is below the
    total); tau_min = tau_max is that point.
    """

    value: float
    low: float
    high: float
    slope: float
    tau_ref: float
    tau_min: float
    tau_max: float
    points: int
    kind: str


@dataclass(frozen=True)
class BiasInstability:
    """The curve's minimum ``minimum`` [low, high] at ``tau`` s, and B = minimum / 0.664.

    ``at_edge`` is True when the minimum is at the shortest or the longest cluster time: no floor
    shows (the curve still falls at the end, or rises from the start), so both numbers are only
    upper bounds of the bias instability.
    """

    minimum: float
    low: float
    high: float
    tau: float
    value: float
    at_edge: bool


@dataclass(frozen=True)
class AxisNoise:
    """One axis: ``sensor`` is ``"gyro"`` (rad/s) or ``"acc"`` (m/s^2); ``lsb`` its resolution if quantised."""

    name: str
    sensor: str
    allan: AllanDeviation
    white: SlopeFit
    bias: BiasInstability
    random_walk: SlopeFit
    lsb: float | None


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(np.int8), [0]))))
    return list(zip(edges[::2], edges[1::2]))


def _slope_line(a: AllanDeviation, slope: float, tau_ref: float, prefer_long: bool, min_m: int = 1,
                other=None) -> SlopeFit:
    """The fixed-slope line of one noise term: fitted on its longest run of matching points, else a bound.

    ``other`` (n,) is the Allan variance of the terms already identified; it is taken out of the
    points first, so the transition into a neighbouring term does not bias the line.
    """
    scale = (a.tau / tau_ref) ** slope
    on_line = (np.abs(a.slope - slope) <= SLOPE_TOLERANCE) & (a.m >= min_m)
    own = 1.0 - (np.zeros(len(a.tau)) if other is None else other / a.adev ** 2)  # this term's share
    runs = [(i, j) for i, j in _runs(on_line) if np.count_nonzero(own[i:j] >= MIN_SHARE) >= MIN_RUN]
    if not runs:
        # The least of many noisy upper limits would be biased low, so the bound is taken at the end
        # of the curve where this term would show most (shortest tau for white, longest for the walk).
        k = len(a.tau) - 1 if prefer_long else 0
        bound = float(a.high[k] / scale[k])
        return SlopeFit(bound, 0.0, bound, slope, tau_ref, float(a.tau[k]), float(a.tau[k]), 1, "upper bound")
    i, j = max(runs, key=lambda r: (r[1] - r[0], r[0] if prefer_long else -r[0]))
    use = np.arange(i, j)[own[i:j] >= MIN_SHARE]
    # var(ln sigma) ~ 1/(2 edf). Neighbouring points share most of their samples, so weights of edf^2
    # lean on the best-determined ones: over 60 seeds this scatters less than weights of edf.
    w = (a.edf[use] * own[use]) ** 2
    w = w / np.sum(w)
    level = np.log(a.adev[use] / scale[use]) + 0.5 * np.log(own[use])
    # ln of a chi^2 variance estimate is low by E ln(chi2_nu / nu) = digamma(nu/2) - ln(nu/2): -10 %
    # at nu = 5, which is where random walks are read.
    nu = a.edf[use]
    value = math.exp(float(w @ (level - 0.5 * (special.digamma(nu / 2.0) - np.log(nu / 2.0)))))
    # The points come from the same samples and are strongly correlated, so averaging them does not
    # narrow the interval: the log bounds are averaged with the same weights, which is exact for
    # fully correlated points and too wide otherwise. Taking out `other` widens each by 1/own.
    low = math.exp(float(w @ (level + np.log(a.low[use] / a.adev[use]) / own[use])))
    high = math.exp(float(w @ (level + np.log(a.high[use] / a.adev[use]) / own[use])))
    return SlopeFit(value, low, high, slope, tau_ref, float(a.tau[use[0]]), float(a.tau[use[-1]]), len(use), "fit")


def _line_variance(fit: SlopeFit, tau: np.ndarray) -> np.ndarray:
    if fit.kind != "fit":  # a bound is no estimate: taking it out could remove more than is there
        return np.zeros(len(tau))
    return (fit.value * (tau / fit.tau_ref) ** fit.slope) ** 2


def _bias_instability(a: AllanDeviation) -> BiasInstability:
    k = int(np.argmin(a.adev))
    return BiasInstability(float(a.adev[k]), float(a.low[k]), float(a.high[k]), float(a.tau[k]),
                           float(a.adev[k] / FLICKER_FACTOR), k in (0, len(a.tau) - 1))


def resolution(rate) -> float | None:
    """The step between the signal's levels when it is quantised (an ADC's LSB), else None.

    Quantisation of the rate itself is white: it adds LSB / sqrt(12 f_s) to the noise density
    (in quadrature) when the noise spans a count or more.

    Parameters
    ----------
    rate : array_like, shape (N,)
        One axis of samples, in any unit.

    Returns
    -------
    float or None
        The smallest step between the levels (the LSB), in the unit of ``rate``, or None when not quantised.
    """
    levels = np.unique(np.asarray(rate, dtype=float))
    if len(levels) < 2 or len(levels) > max(8, len(rate) // 20):
        return None
    steps = np.diff(levels)
    lsb = float(steps.min())
    return lsb if np.allclose(steps / lsb, np.round(steps / lsb), atol=1e-3) else None


def analyse_axis(rate, sample_rate_hz: float, name: str = "axis", sensor: str = "gyro", **kwargs) -> AxisNoise:
    """Allan deviation and the three noise terms of one axis; ``kwargs`` go to :func:`allan_deviation`.

    Parameters
    ----------
    rate : array_like, shape (N,)
        One axis of samples: rad/s for a gyro, m/s^2 for an accelerometer.
    sample_rate_hz : float
        Sample rate, Hz.
    name : str, optional
        The axis' label ("gyro x", ...).
    sensor : {"gyro", "acc"}, optional
        Which sensor the samples are from (sets the units of the terms).
    **kwargs
        ``points_per_decade``, ``max_fraction``, ``confidence`` of :func:`allan_deviation`.

    Returns
    -------
    AxisNoise
        The Allan deviation, white noise (rad/s/sqrt(Hz) or m/s^2/sqrt(Hz)), bias instability
        (rad/s or m/s^2), random walk (rad/s^2/sqrt(Hz) or m/s^3/sqrt(Hz)) and the quantisation step.

    Raises
    ------
    NoiseInputError
        For another sensor, or as :func:`allan_deviation` raises it.
    """
    if sensor not in ("gyro", "acc"):
        raise NoiseInputError(f"sensor must be 'gyro' or 'acc', got {sensor!r}")
    a = allan_deviation(rate, sample_rate_hz, **kwargs)
    # White first on its own, the random walk without it, then white again without the walk.
    white = _slope_line(a, -0.5, 1.0, prefer_long=False)
    walk = _slope_line(a, 0.5, 3.0, prefer_long=True, min_m=RW_MIN_M, other=_line_variance(white, a.tau))
    white = _slope_line(a, -0.5, 1.0, prefer_long=False, other=_line_variance(walk, a.tau))
    return AxisNoise(name, sensor, a, white, _bias_instability(a), walk, resolution(rate))
