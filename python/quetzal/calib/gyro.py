"""Rate-gyro calibration on a rate table: plateaus, the paper's per-axis fit, a full error model.

Pure functions on numpy arrays; results are frozen dataclasses. Units: reference
rates in deg/s on the sensor axes; readings ("raw") in the sensor's own unit,
named by ``raw_unit`` (ADC ``counts`` or nominal ``deg/s``); specific force in
m/s^2; temperature in deg C. The calibration is what the firmware applies
(firmware/include/quetzal/qz_gyro.h): ``omega = matrix @ (raw - bias)``, with
``matrix`` in rad/s per raw unit.

Both models fit ``reading = S @ rate + b`` to plateau means (rate in deg/s,
reading in raw units): ``--model paper`` is S = diag(m) fitted one axis at a
time from that axis' turning plateaus and the rest plateaus ((1.10)-(1.12),
corrected as (1.13)-(1.15)); ``--model full`` fits the whole S (scale and
cross-axis terms) and b from every plateau at once, optionally with
``G @ f`` (g-sensitivity, f the specific force) and a polynomial in
temperature. The static (boot) bias is in :mod:`quetzal.calib.gyro_static`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from quetzal.calib.gyro_full import FullFit, fit_full
from quetzal.calib.gyro_plateaus import AXES, GyroCalibrationError, GyroRecord, find_plateaus

__all__ = ["AxisLine", "GyroCalibration", "fit_line", "fit_paper", "calibrate", "apply_calibration",
           "DEG", "MODELS", "DRIFT_MODES"]

DEG = math.pi / 180.0
MODELS = ("paper", "full")
DRIFT_MODES = ("auto", "off")


@dataclass(frozen=True)
class AxisLine:
    """The paper's fit ``reading = m * rate + b`` of one axis, (1.10)-(1.12).

    ``m`` in raw units per deg/s, ``b`` in raw units, their standard errors from
    the least-squares covariance; ``rates_dps`` and ``readings`` are the points.
    """

    axis: str
    m: float
    b: float
    m_se: float
    b_se: float
    rates_dps: np.ndarray
    readings: np.ndarray
    residual_rms: float  # raw units

    @property
    def gain(self) -> float:
        """The normalised gain 1/m of (1.13)-(1.15), deg/s per raw unit.

        Returns
        -------
        float
            ``1 / m``, deg/s per raw unit.
        """
        return 1.0 / self.m


@dataclass(frozen=True, eq=False)
class GyroCalibration:
    """A calibration: ``omega [rad/s] = matrix @ (raw - bias - G @ f - temperature terms)``.

    ``sensitivity`` is S (3, 3), raw units per deg/s; ``matrix`` = inv(S) in rad/s
    per raw unit; ``*_se`` are standard errors of the same shape. ``axes`` are the
    calibrated axes (the paper model leaves an axis that never turns as NaN).
    ``g_sensitivity`` (3, 3) raw units per m/s^2 or None; ``temp_coeffs`` (3, d)
    raw units per deg C^k, k = 1..d, about ``temp_ref_c``. ``residuals_dps`` (K, 3)
    is corrected plateau rate minus reference (NaN where not used).
    """

    model: str
    raw_unit: str
    bias: np.ndarray
    bias_se: np.ndarray
    matrix: np.ndarray
    matrix_se: np.ndarray
    sensitivity: np.ndarray
    sensitivity_se: np.ndarray
    axes: str
    plateaus: tuple
    used: np.ndarray
    residuals_dps: np.ndarray
    residual_rms_dps: float
    residual_max_dps: float
    full_scale_dps: float
    g_sensitivity: np.ndarray | None = None
    g_sensitivity_se: np.ndarray | None = None
    temp_degree: int = 0
    temp_ref_c: float = float("nan")
    temp_coeffs: np.ndarray = field(default_factory=lambda: np.zeros((3, 0)))
    temp_coeffs_se: np.ndarray = field(default_factory=lambda: np.zeros((3, 0)))
    lines: tuple = ()
    notes: tuple = ()

    @property
    def residual_rms_ppm_fs(self) -> float:
        """Residual RMS in parts per million of the calibrated full scale (the largest plateau rate).

        Returns
        -------
        float
            ``1e6 * residual_rms_dps / full_scale_dps``, ppm of full scale.
        """
        return 1e6 * self.residual_rms_dps / self.full_scale_dps


def fit_line(x, y) -> tuple[float, float, float, float, float]:
    """Least squares ``y = m x + b`` as the paper does it: the normal equations by Gaussian elimination.

    Parameters
    ----------
    x, y : array_like, shape (n,)
        The points, n at least 3, in any consistent units (the paper: rate in deg/s, reading).

    Returns
    -------
    tuple of float
        (m, b, m_se, b_se, residual_rms): slope, intercept, their standard errors (the usual
        s^2 (X'X)^-1 with s^2 = RSS / (n - 2)) and the RMS residual, in the units of y (m: y per x).
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = len(x)
    sx, sy, sxx, sxy = x.sum(), y.sum(), (x * x).sum(), (x * y).sum()
    # [sxx sx; sx n] [m; b] = [sxy; sy]: eliminate m from the second row, back-substitute.
    pivot = n - sx * sx / sxx
    b = (sy - sx * sxy / sxx) / pivot
    m = (sxy - sx * b) / sxx
    resid = y - (m * x + b)
    s2 = float(resid @ resid) / (n - 2)
    det = n * sxx - sx * sx
    return float(m), float(b), math.sqrt(s2 * n / det), math.sqrt(s2 * sxx / det), math.sqrt(float(resid @ resid) / n)


def fit_paper(plateaus, axes: str = AXES) -> dict[str, AxisLine]:
    """Per axis, ``reading = m rate + b`` on that axis' turning plateaus and the rest plateaus.

    Parameters
    ----------
    plateaus : sequence of Plateau
        From :func:`find_plateaus`, of one or more logs.
    axes : str
        The axes to fit, e.g. "xyz"; those with no turning plateau are left out of the result.

    Returns
    -------
    dict of str to AxisLine
        {axis: its line}: m in readings per deg/s, b in readings, with standard errors.

    Raises
    ------
    GyroCalibrationError
        If an axis has fewer than three points.
    """
    out = {}
    for i, axis in enumerate(AXES):
        if axis not in axes or not any(p.kind == axis and not p.saturated for p in plateaus):
            continue
        pts = [p for p in plateaus if p.kind in ("rest", axis) and not p.saturated]
        if len(pts) < 3:
            raise GyroCalibrationError(
                f"too few plateaus for the {axis} axis: {len(pts)} (rest and turning about {axis}), "
                "the paper's line fit needs at least 3")
        x = np.array([p.ref_dps[i] for p in pts])
        y = np.array([p.raw_mean[i] for p in pts])
        m, b, m_se, b_se, rms = fit_line(x, y)
        if m == 0 or abs(m) <= 5 * m_se:
            raise GyroCalibrationError(f"the {axis} reading does not follow the rate (a dead or disconnected "
                                       f"sensor?): m = {m:.3g} +- {m_se:.2g}")
        out[axis] = AxisLine(axis, m, b, m_se, b_se, x, y, rms)
    return out


def apply_calibration(cal: GyroCalibration, raw, temp_c=None, force_mps2=None) -> np.ndarray:
    """Body rates from readings, as the firmware would apply ``cal``.

    Parameters
    ----------
    cal : GyroCalibration
        A fit of :func:`calibrate`.
    raw : array_like, shape (N, 3)
        Readings in ``cal.raw_unit`` (ADC counts or deg/s).
    temp_c : array_like, shape (N,), optional
        Sensor temperature, deg C, for the bias temperature polynomial (ignored without one).
    force_mps2 : array_like, shape (N, 3), optional
        Specific force on the sensor axes, m/s^2, for the g-sensitivity (ignored without one).

    Returns
    -------
    numpy.ndarray, shape (N, 3)
        Body rates, rad/s.
    """
    corrected = np.atleast_2d(np.asarray(raw, float)) - cal.bias
    if cal.g_sensitivity is not None and force_mps2 is not None:
        corrected = corrected - np.atleast_2d(np.asarray(force_mps2, float)) @ cal.g_sensitivity.T
    if cal.temp_degree and temp_c is not None:
        dt = np.asarray(temp_c, float).reshape(-1, 1) - cal.temp_ref_c
        corrected = corrected - (dt ** np.arange(1, cal.temp_degree + 1)) @ cal.temp_coeffs.T
    return corrected @ cal.matrix.T


def calibrate(records, model: str = "full", *, tolerance_dps: float = 0.2, min_duration_s: float = 2.0,
              settle_s: float = 0.5, temp_degree="auto", g_sensitivity: str = "auto",
              min_temp_span_c: float = 2.0, drift: str = "auto") -> GyroCalibration:
    """Finds the plateaus of each record and fits ``model`` ("paper" or "full") to all of them.

    ``temp_degree`` is "auto" or 0..3, ``g_sensitivity`` "auto", "on" or "off",
    ``drift`` "auto" (the bias wanders as a random walk from each log's start,
    its size estimated from the data, possibly zero) or "off" (a constant bias,
    least squares on the plateau means): full model only, see
    :func:`quetzal.calib.gyro_full.fit_full`.

    Parameters
    ----------
    records : sequence of GyroRecord
        The rate-table logs, fitted together (one per axis to calibrate all three).
    model : {"paper", "full"}
        The paper's per-axis lines, or scale, cross-axis terms and bias at once.
    tolerance_dps : float
        How constant the reference must stay on a plateau, deg/s.
    min_duration_s : float
        The shortest plateau, s.
    settle_s : float
        Samples dropped at each end of a plateau, s.
    temp_degree : "auto" or int
        The bias temperature polynomial's degree, 0..3 (full model).
    g_sensitivity : {"auto", "on", "off"}
        Fit the g-sensitivity (full model).
    min_temp_span_c : float
        The temperature span, deg C, below which "auto" fits no temperature term.
    drift : {"auto", "off"}
        The bias as a random walk, or constant (full model).

    Returns
    -------
    GyroCalibration
        omega = matrix (raw - bias): ``matrix`` (3, 3) rad/s per reading unit, ``bias`` (3,) in
        readings, with standard errors, the plateaus used and the residuals in deg/s.

    Raises
    ------
    GyroCalibrationError
        (one line) For data that cannot support the fit.
    """
    records = [records] if isinstance(records, GyroRecord) else list(records)
    if model not in MODELS:
        raise GyroCalibrationError(f"unknown model {model!r}: one of {', '.join(MODELS)}")
    if not records:
        raise GyroCalibrationError("no logs given")
    if drift not in DRIFT_MODES:
        raise GyroCalibrationError(f"drift must be {' or '.join(DRIFT_MODES)}, got {drift!r}")
    units = sorted({r.raw_unit for r in records})
    if len(units) > 1:
        raise GyroCalibrationError(f"mixed units: the logs' readings are in {' and '.join(units)}; "
                                   "calibrate one unit at a time")
    found = [find_plateaus(r, tolerance_dps, min_duration_s, settle_s) for r in records]
    plateaus = tuple(p for ps in found for p in ps)
    owner = np.repeat(np.arange(len(records)), [len(ps) for ps in found])
    notes = []
    if not plateaus:
        raise GyroCalibrationError(f"too few plateaus: none found (the reference is never constant within "
                                   f"{tolerance_dps:g} deg/s for {min_duration_s:g} s)")
    if all(p.kind == "rest" for p in plateaus):
        if max(float(np.abs(r.ref_dps).max()) for r in records) > tolerance_dps:
            raise GyroCalibrationError(f"too few plateaus: the reference moves but never holds a rate within "
                                       f"{tolerance_dps:g} deg/s for {min_duration_s:g} s")
        raise GyroCalibrationError(f"the reference never moves: all {len(plateaus)} plateaus are at rest")
    saturated = sum(p.saturated for p in plateaus)
    if saturated:
        notes.append(f"{saturated} plateau(s) touch an ADC rail and are left out")
    if model == "paper":
        return _paper_calibration(plateaus, units[0], notes)
    # The drift model factors hundreds of small (~200 x 200) covariances: a multithreaded BLAS
    # splits each over every core and, on a small busy machine, its threads mostly wait on each
    # other (a 180 x 180 Cholesky: 2.4 ms on two busy cores, 0.13 ms on one thread).
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        fit = fit_full(plateaus, temp_degree=temp_degree, g_sensitivity=g_sensitivity,
                       min_temp_span_c=min_temp_span_c, samples=records if drift == "auto" else None, owner=owner)
    return _full_calibration(fit, plateaus, units[0], notes + list(fit.notes))


def _paper_calibration(plateaus, raw_unit, notes) -> GyroCalibration:
    lines = fit_paper(plateaus)
    if not lines:
        raise GyroCalibrationError("too few plateaus: every turning plateau touches an ADC rail")
    nan3 = np.full(3, np.nan)
    m, b, m_se, b_se = nan3.copy(), nan3.copy(), nan3.copy(), nan3.copy()
    for i, axis in enumerate(AXES):
        if axis in lines:
            ln = lines[axis]
            m[i], b[i], m_se[i], b_se[i] = ln.m, ln.b, ln.m_se, ln.b_se
        else:
            rest = np.array([p.raw_mean[i] for p in plateaus if p.kind == "rest" and not p.saturated])
            if len(rest):  # the bias is still measured, only the scale is not
                b[i], b_se[i] = rest.mean(), rest.std(ddof=1) / math.sqrt(len(rest)) if len(rest) > 1 else np.nan
            notes.append(f"{axis} axis: no turning plateaus, scale not calibrated (its matrix entry is NaN; "
                         "the bias is the rest plateaus' mean)")
    axes = "".join(lines)
    used = np.array([not p.saturated and (p.kind == "rest" or p.kind in axes) for p in plateaus])
    raw = np.array([p.raw_mean for p in plateaus])
    ref = np.array([p.ref_dps for p in plateaus])
    resid = np.where(used[:, None], (raw - b) / m - ref, np.nan)
    notes.append("paper model: cross-axis terms are not modelled; the residuals include them")
    return _result("paper", raw_unit, b, b_se, np.diag(m), np.diag(m_se), axes, plateaus, used, resid,
                   lines=tuple(lines.values()), notes=tuple(notes))


def _full_calibration(fit: FullFit, plateaus, raw_unit, notes) -> GyroCalibration:
    raw = np.array([p.raw_mean for p in plateaus])
    ref = np.array([p.ref_dps for p in plateaus])
    offset = np.broadcast_to(fit.b, raw.shape).copy()
    if fit.drift is not None:  # the bias as it had wandered over each plateau
        offset += fit.drift
    if fit.g is not None:
        offset += np.array([p.force_mps2 for p in plateaus]) @ fit.g.T
    if fit.temp_degree:
        dt = np.array([p.temp_c for p in plateaus]).reshape(-1, 1) - fit.temp_ref_c
        offset += (dt ** np.arange(1, fit.temp_degree + 1)) @ fit.temp_coeffs.T
    resid = (raw - offset) @ np.linalg.inv(fit.s).T - ref
    resid[~fit.used] = np.nan
    return _result("full", raw_unit, fit.b, fit.b_se, fit.s, fit.s_se, AXES, plateaus, fit.used, resid,
                   s_cov=fit.s_cov, g_sensitivity=fit.g, g_sensitivity_se=fit.g_se, temp_degree=fit.temp_degree,
                   temp_ref_c=fit.temp_ref_c,
                   temp_coeffs=fit.temp_coeffs, temp_coeffs_se=fit.temp_coeffs_se, notes=tuple(notes))


def _result(model, raw_unit, b, b_se, s, s_se, axes, plateaus, used, resid, s_cov=None, **extra) -> GyroCalibration:
    if s_cov is None:  # the paper model: diagonal, independent axes
        with np.errstate(invalid="ignore", divide="ignore"):
            matrix = np.diag(DEG / np.diag(s))
            matrix_se = np.diag(DEG * np.diag(s_se) / np.diag(s) ** 2)
    else:
        inv = np.linalg.inv(s)
        matrix = DEG * inv
        # d(inv S) = -inv dS inv: J[(a,b),(i,j)] = -inv[a,i] inv[j,b]; cov(vec S) is row-major.
        jac = -np.einsum("ai,jb->abij", inv, inv).reshape(9, 9)
        matrix_se = DEG * np.sqrt(np.diag(jac @ s_cov @ jac.T)).reshape(3, 3)
    good = resid[np.isfinite(resid)]
    ref = np.array([p.ref_dps for p, u in zip(plateaus, used) if u])
    return GyroCalibration(
        model=model, raw_unit=raw_unit, bias=np.asarray(b, float), bias_se=np.asarray(b_se, float), matrix=matrix,
        matrix_se=matrix_se, sensitivity=np.asarray(s, float), sensitivity_se=np.asarray(s_se, float), axes=axes,
        plateaus=tuple(plateaus), used=np.asarray(used, bool), residuals_dps=resid,
        residual_rms_dps=float(np.sqrt(np.mean(good**2))), residual_max_dps=float(np.max(np.abs(good))),
        full_scale_dps=float(np.max(np.abs(ref))), **extra)
