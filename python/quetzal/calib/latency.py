"""The gyro's delay behind a rate table, and the estimator's ``latency_s`` from it (docs/calibration.md, "Latency").

Model, per log: ``raw(t) = a · ref(t − d) + c`` on the gyro axis that sees the table, with
``ref`` the table's rate (deg/s, linearly interpolated between its samples). For each candidate
delay ``d`` the scale ``a`` and offset ``c`` are a linear least-squares fit; ``d`` minimises the
residual, first on a grid, then by Brent's method between the grid's neighbours. Only where the
rate changes does ``d`` matter, so a log needs rate steps; each step is also fitted alone, and
the spread of those delays is a second uncertainty beside the one from the residual and the
curvature (Gauss-Newton); the larger is reported.

The estimator integrates each gyro sample as the mean rate over the period it ends, which
already lags the instant of the sample by half a period, so ``latency_s = max(0, d − T/2)``
(T the estimator's period), as quetzal.bench.attitude does with a delay measured against optics.
The result's own ``latency_s`` takes T from the log; ``quetzal params --latency`` takes it from
the firmware's estimator rate, since d, the sensor's delay in seconds, holds at any rate.

Pure functions on :class:`~quetzal.calib.gyro_plateaus.GyroRecord`; files are quetzal.cli.calibrate_latency's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quetzal.calib.gyro_plateaus import AXES, GyroRecord

__all__ = ["LatencyError", "Step", "LogDelay", "LatencyCalibration", "find_steps", "fit_delay", "measure_delay",
           "calibrate_latency", "latency_setting", "LATENCY_MAX_S"]

LATENCY_MAX_S = 0.1       # the firmware's EST_LATENCY range (qz_ahrs_check_settings)
MIN_R2 = 0.5              # below this the gyro axis does not follow the table: wrong axis, or no signal
RATE_MISMATCH = 0.01      # logs whose sample rates differ by more than this fraction are not combined


class LatencyError(ValueError):
    """A log or setting the delay cannot be measured from; the message is one line."""


@dataclass(frozen=True)
class Step:
    """One change of the table rate: from ``start_s`` to ``end_s`` by ``change_dps``, and the delay
    fitted to it alone (NaN when that fit ends at the search's edge)."""

    start_s: float
    end_s: float
    change_dps: float
    delay_s: float


@dataclass(frozen=True, eq=False)
class LogDelay:
    """The delay of one log's gyro axis behind its table.

    ``delay_se_s`` is the larger of ``se_fit_s`` (residual and curvature) and ``se_spread_s`` (the
    steps' spread over the square root of their number; NaN with fewer than 3 steps). ``scale``
    is raw units per deg/s, ``offset`` and ``residual_rms`` raw units; ``r2`` the fraction of the
    reading's variance the fit explains. ``grid_s``/``grid_rms`` are the residual against delay.
    """

    source: str
    axis: str
    reference_axis: str
    sample_rate_hz: float
    delay_s: float
    delay_se_s: float
    se_fit_s: float
    se_spread_s: float
    scale: float
    offset: float
    residual_rms: float
    r2: float
    raw_unit: str
    samples: int
    steps: tuple
    grid_s: np.ndarray
    grid_rms: np.ndarray


@dataclass(frozen=True, eq=False)
class LatencyCalibration:
    """The logs' delays combined (inverse-variance mean) and the estimator setting from it."""

    logs: tuple
    delay_s: float
    delay_se_s: float
    sample_rate_hz: float
    latency_s: float
    notes: tuple


def latency_setting(delay_s: float, sample_rate_hz: float) -> float:
    """``latency_s`` for a measured delay: d − T/2, clipped to [0, LATENCY_MAX_S].

    Parameters
    ----------
    delay_s : float
        Measured delay of the gyro behind the reference, s.
    sample_rate_hz : float
        The log's sample rate, Hz (T = 1 / rate).

    Returns
    -------
    float
        The firmware's ``latency_s`` setting, s.
    """
    return min(max(delay_s - 0.5 / sample_rate_hz, 0.0), LATENCY_MAX_S)


def find_steps(t: np.ndarray, ref: np.ndarray, tolerance_dps: float, margin_s: float) -> list[tuple[int, int]]:
    """Index spans [i0, i1) where the reference changes: it moves by more than ``tolerance_dps`` across
    the 50 ms (at least one sample each side) around each sample of the span, runs closer than 0.2 s
    merged. A span within ``margin_s`` of either end of the log is left out, since the delay needs the
    reference on both sides of it.

    Parameters
    ----------
    t : numpy.ndarray, shape (N,)
        Sample times, s, increasing.
    ref : numpy.ndarray, shape (N,)
        Reference rate, deg/s.
    tolerance_dps : float
        Smallest change across 50 ms that counts as a step, deg/s.
    margin_s : float
        Spans closer than this to either end of the log are dropped, s.

    Returns
    -------
    list of (int, int)
        Index spans [i0, i1) of the reference's steps, in time order.
    """
    n = len(t)
    h = max(1, int(round(0.025 / float(np.median(np.diff(t))))))
    moving = np.zeros(n, bool)
    moving[h:n - h] = np.abs(ref[2 * h:] - ref[:n - 2 * h]) > tolerance_dps
    edges = np.flatnonzero(np.diff(np.r_[0, moving.astype(np.int8), 0]))
    spans = []
    for i0, i1 in zip(edges[::2], edges[1::2]):
        if spans and t[i0] - t[spans[-1][1] - 1] < 0.2:
            spans[-1] = (spans[-1][0], int(i1))
        else:
            spans.append((int(i0), int(i1)))
    # A change already under way when the log starts (or still when it ends) has no reference
    # level on that side. A window first reaches past the tolerance h samples before the change
    # itself: trim that.
    spans = [(i0 + h, max(i1 - h, i0 + h + 1)) for i0, i1 in spans if i0 > h and i1 < n - h]
    return [(i0, i1) for i0, i1 in spans if t[i0] - t[0] >= margin_s and t[-1] - t[i1 - 1] >= margin_s]


def _line(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """(a, c, sum of squares) of y = a x + c."""
    xm, ym = x.mean(), y.mean()
    sxx = float(np.dot(x - xm, x - xm))
    a = float(np.dot(x - xm, y - ym)) / sxx if sxx > 0 else 0.0
    c = ym - a * xm
    r = y - a * x - c
    return a, float(c), float(np.dot(r, r))


def fit_delay(t, ref, raw, use, max_delay_s: float):
    """The least-squares delay of ``raw[use]`` behind ``ref`` (both sampled at ``t``) in [−max, max]:
    (d, a, c, ss, se_fit, grid_s, grid_ss), d NaN when the best is at the search's edge.
    ``use`` must keep t − d inside the log for every d.

    Parameters
    ----------
    t : numpy.ndarray, shape (N,)
        Sample times, s.
    ref : numpy.ndarray, shape (N,)
        Reference rate, deg/s.
    raw : numpy.ndarray, shape (N,)
        Gyro readings of one axis, raw units.
    use : numpy.ndarray of bool, shape (N,)
        The samples to fit.
    max_delay_s : float
        Half-width of the delay search, s.

    Returns
    -------
    tuple
        (d, a, c, ss, se_fit, grid_s, grid_ss): delay d in s (NaN at the search's edge), the line
        raw = a * ref(t - d) + c (a in raw units per deg/s, c in raw units), its residual sum of squares
        (raw units^2), the delay's standard error in s (inf when unknown), the trial delays (M,) in s and
        the residual sum of squares at each (M,).
    """
    from scipy.optimize import minimize_scalar

    tu, y = t[use], raw[use]
    ss_at = lambda d: _line(np.interp(tu - d, t, ref), y)[2]  # noqa: E731
    period = float(np.median(np.diff(t)))
    # A quarter sample, but at most 401 trial delays (a fast log has many samples to interpolate).
    step = max(min(period / 4.0, max_delay_s / 50.0), max_delay_s / 200.0)
    grid = np.linspace(-max_delay_s, max_delay_s, int(round(2.0 * max_delay_s / step)) + 1)
    curve = np.array([ss_at(d) for d in grid])
    k = int(np.argmin(curve))
    if k in (0, len(grid) - 1):
        a, c, ss = _line(np.interp(tu - grid[k], t, ref), y)
        return math.nan, a, c, ss, math.inf, grid, curve
    best = minimize_scalar(ss_at, bounds=(grid[k - 1], grid[k + 1]), method="bounded",
                           options={"xatol": 1e-4 * step})
    d = float(best.x) if best.fun <= curve[k] else float(grid[k])
    x = np.interp(tu - d, t, ref)
    a, c, ss = _line(x, y)
    # Gauss-Newton: d(model)/dd = -a ref'(t - d), the slope of the interpolating segment.
    j = np.clip(np.searchsorted(t, tu - d) - 1, 0, len(t) - 2)
    slope = (ref[j + 1] - ref[j]) / (t[j + 1] - t[j])
    jac = np.stack([x, np.ones_like(x), -a * slope], axis=1)
    dof = max(len(y) - 3, 1)
    try:
        cov = np.linalg.inv(jac.T @ jac) * (ss / dof)
        se = math.sqrt(max(float(cov[2, 2]), 0.0))
    except np.linalg.LinAlgError:
        se = math.inf
    return d, a, c, ss, se, grid, curve


def measure_delay(rec: GyroRecord, axis: str | None = None, *, max_delay_s: float = 0.05,
                  tolerance_dps: float = 0.5) -> LogDelay:
    """The delay of the gyro ``axis`` (default: the table's) of one rate-table log behind its reference.

    The reference is the reference column with the widest range (the table axis, signed as
    logged); readings at the ADC's rails are left out.

    Parameters
    ----------
    rec : GyroRecord
        A rate-table log: times (N,) s, readings (N, 3) raw units, reference rates (N, 3) deg/s.
    axis : {"x", "y", "z"} or None, optional
        The gyro axis to fit; by default the reference axis with the widest range.
    max_delay_s : float, optional
        Half-width of the delay search, s, in (0, LATENCY_MAX_S].
    tolerance_dps : float, optional
        Smallest reference change across 50 ms that counts as a step, deg/s.

    Returns
    -------
    LogDelay
        The delay and its standard errors (s), the fitted line, r^2, the per-step delays and the search curve.

    Raises
    ------
    LatencyError
        When the log has no rate step, too few usable samples, a gyro axis that does not follow the
        table, or a best delay at the search's edge.
    """
    if not (math.isfinite(max_delay_s) and 0.0 < max_delay_s <= LATENCY_MAX_S):
        raise LatencyError(f"the delay search must be in (0, {LATENCY_MAX_S:g}] s, got {max_delay_s!r}")
    if axis is not None and axis not in AXES:
        raise LatencyError(f"axis must be one of x, y, z, got {axis!r}")
    t, src = rec.t, rec.source
    span = np.ptp(rec.ref_dps, axis=0)
    r_axis = int(np.argmax(span))
    g_axis = AXES.index(axis) if axis is not None else r_axis
    ref, raw = rec.ref_dps[:, r_axis], rec.raw[:, g_axis]
    steps = find_steps(t, ref, tolerance_dps, max_delay_s)
    if not steps:
        raise LatencyError(f"{src}: the table rate never changes by more than {tolerance_dps:g} deg/s in 50 ms "
                           f"away from the log's ends: a constant-rate log cannot show a delay (record rate steps; "
                           f"for a noisy reference, raise --tolerance)")
    use = (t - t[0] >= max_delay_s) & (t[-1] - t >= max_delay_s)
    if rec.rails is not None:
        use &= (raw > rec.rails[0]) & (raw < rec.rails[1])
    if use.sum() < 10:
        raise LatencyError(f"{src}: only {int(use.sum())} usable samples (at least 10 away from the ends and rails)")
    d, a, c, ss, se_fit, grid, curve = fit_delay(t, ref, raw, use, max_delay_s)
    y = raw[use]
    total = float(np.dot(y - y.mean(), y - y.mean()))
    r2 = 1.0 - ss / total if total > 0 else 0.0
    if r2 < MIN_R2:
        raise LatencyError(f"{src}: gyro {AXES[g_axis]} does not follow the table (which turns about "
                           f"{AXES[r_axis]}): the best fit explains {100 * max(r2, 0):.1f} % of its variance; "
                           "is --axis right?")
    if not math.isfinite(d):
        raise LatencyError(f"{src}, gyro {AXES[g_axis]}: the best delay is at the edge of the search: the gyro "
                           f"does not follow the table within +-{max_delay_s * 1e3:g} ms (raise --max-delay, "
                           "or check the log's time stamps)")
    fitted = []
    for k, (i0, i1) in enumerate(steps):
        # Each step with the plateaus either side, cut half-way to its neighbours.
        lo = (steps[k - 1][1] + i0) // 2 if k else 0
        hi = (i1 + steps[k + 1][0]) // 2 if k + 1 < len(steps) else len(t)
        seg = use.copy()
        seg[:lo], seg[hi:] = False, False
        # A step the gyro cannot be fitted to alone (NaN) still counts in the whole fit.
        dk = fit_delay(t, ref, raw, seg, max_delay_s)[0]
        fitted.append(Step(float(t[i0]), float(t[i1 - 1]), float(ref[i1 - 1] - ref[i0]), float(dk)))
    ds = np.array([s.delay_s for s in fitted if math.isfinite(s.delay_s)])
    se_spread = float(np.std(ds, ddof=1) / math.sqrt(len(ds))) if len(ds) >= 3 else math.nan
    se = max(se_fit, se_spread) if math.isfinite(se_spread) else se_fit
    return LogDelay(src, AXES[g_axis], AXES[r_axis], rec.sample_rate_hz, d, se, se_fit, se_spread, a, c,
                    math.sqrt(ss / max(len(y) - 3, 1)), r2, rec.raw_unit, int(use.sum()), tuple(fitted),
                    grid, np.sqrt(curve / max(len(y) - 3, 1)))


def calibrate_latency(records, axis: str | None = None, *, max_delay_s: float = 0.05,
                      tolerance_dps: float = 0.5) -> LatencyCalibration:
    """Each record's delay (:func:`measure_delay`), their inverse-variance mean and ``latency_s``.

    The logs must share one sample rate (T/2 of it is taken off the delay). When they disagree by
    more than their uncertainties allow (chi-square per degree of freedom above 1), the
    combined uncertainty is scaled up by its square root.

    Parameters
    ----------
    records : iterable of GyroRecord
        Rate-table logs at one sample rate.
    axis : {"x", "y", "z"} or None, optional
        The gyro axis to fit, as :func:`measure_delay` takes it.
    max_delay_s : float, optional
        Half-width of the delay search, s.
    tolerance_dps : float, optional
        Smallest reference change across 50 ms that counts as a step, deg/s.

    Returns
    -------
    LatencyCalibration
        The per-log delays, the combined delay and its standard error (s), the sample rate (Hz),
        the firmware's ``latency_s`` (s) and notes.

    Raises
    ------
    LatencyError
        For no logs, logs at different sample rates, or any log :func:`measure_delay` refuses.
    """
    records = list(records)
    if not records:
        raise LatencyError("no logs given")
    logs = tuple(measure_delay(r, axis, max_delay_s=max_delay_s, tolerance_dps=tolerance_dps) for r in records)
    rates = np.array([lg.sample_rate_hz for lg in logs])
    if np.ptp(rates) > RATE_MISMATCH * rates.min():
        raise LatencyError("the logs have different sample rates (" + ", ".join(f"{r:.4g}" for r in rates)
                           + " Hz): calibrate them separately (the result's latency_s is for one log rate; "
                           "quetzal params --latency works the setting out for the firmware's rate)")
    d = np.array([lg.delay_s for lg in logs])
    se = np.array([lg.delay_se_s for lg in logs])
    notes = []
    if np.all(se > 0) and np.all(np.isfinite(se)):
        w = 1.0 / se**2
        delay, delay_se = float(np.sum(w * d) / np.sum(w)), float(1.0 / math.sqrt(np.sum(w)))
        if len(logs) > 1:
            chi2 = float(np.sum(w * (d - delay) ** 2)) / (len(logs) - 1)
            if chi2 > 1.0:
                delay_se *= math.sqrt(chi2)
                notes.append(f"the logs' delays differ by more than their uncertainties (chi2/dof {chi2:.2g}); "
                             "the combined uncertainty is scaled up to match")
    else:
        delay, delay_se = float(np.mean(d)), float(np.max(se))
    rate = float(np.median(rates))
    latency = latency_setting(delay, rate)
    if delay < 0.5 / rate:
        notes.append(f"the delay ({delay * 1e3:.2f} ms) is within half a sample period ({500 / rate:.2f} ms), "
                     "which the estimator's integration already accounts for: latency_s = 0")
    if delay_se > 1e-3:
        notes.append(f"the delay is uncertain by {delay_se * 1e3:.2f} ms: log faster, or record more rate steps")
    for lg in logs:
        if len(lg.steps) < 3:
            notes.append(f"{lg.source}: {len(lg.steps)} rate step(s); with 3 or more their spread checks the "
                         "uncertainty")
    return LatencyCalibration(logs, delay, delay_se, rate, latency, tuple(notes))
