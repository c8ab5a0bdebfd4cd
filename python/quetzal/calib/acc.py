"""Accelerometer calibration from static orientations: still windows, then a fit to gravity.

After Ferraris et al. 1995 (the six-position method: known orientations) and Tedaldi et al.
2014 ("A robust and easy to implement method for IMU calibration without external
equipments": unknown orientations, only |f| = g in every still window). The sensor is
``raw = K @ f + b`` (raw units, f the specific force in m/s^2); the calibration is what the
firmware applies, ``f = matrix @ (raw - bias)``, matrix = inv(K) in m/s^2 per raw unit.

Models: ``scale_bias`` (K diagonal, 6 parameters) and ``full`` (K with cross-axis terms). Without
reference orientations the fit sees only the norm of f, which cannot tell a rotation of the
sensor frame: ``full`` then fixes it as Tedaldi does, matrix lower-triangular (9 parameters).
When every window has a reference specific force (simulator rate-table logs know the table
axis), ``full`` fits all 12 of K and b against it, Ferraris' way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quetzal.calib.acc_windows import AccCalibrationError, AccRecord, Window, find_windows

__all__ = ["AccCalibration", "AccCalibrationError", "AccRecord", "Window", "calibrate", "apply_calibration",
           "find_windows", "fit_windows", "MODELS", "STANDARD_GRAVITY"]

MODELS = ("scale_bias", "full")
STANDARD_GRAVITY = 9.80665
# Windows whose mean directions are closer than this are one orientation, for the spread count.
DISTINCT_DEG = 15.0
_TRI = [(1, 0), (2, 0), (2, 1)]


@dataclass(frozen=True, eq=False)
class AccCalibration:
    """``f [m/s^2] = matrix @ (raw - bias)``; ``*_se`` standard errors of the same shape (NaN: not fitted)."""

    model: str
    raw_unit: str
    parameters: int
    referenced: bool
    bias: np.ndarray
    bias_se: np.ndarray
    matrix: np.ndarray
    matrix_se: np.ndarray
    windows: tuple
    residuals_mps2: np.ndarray   # per window: |f| - g, or (f - ref) norm when referenced
    residual_rms_mps2: float
    residual_max_mps2: float
    gravity_mps2: float
    orientations: int
    notes: tuple = ()


def _unpack(p, model, referenced):
    if model == "scale_bias":
        return np.diag(p[:3]), p[3:6]
    if referenced:
        return p[:9].reshape(3, 3), p[9:12]
    m = np.diag(p[:3])
    for k, (i, j) in enumerate(_TRI):
        m[i, j] = p[3 + k]
    return m, p[6:9]


def _pack(m, b, model, referenced):
    if model == "scale_bias":
        return np.concatenate([np.diag(m), b])
    if referenced:
        return np.concatenate([m.ravel(), b])
    return np.concatenate([np.diag(m), [m[i, j] for i, j in _TRI], b])


def _distinct(directions) -> int:
    kept = []
    cos = math.cos(math.radians(DISTINCT_DEG))
    for d in directions:
        if all(float(d @ k) < cos for k in kept):
            kept.append(d)
    return len(kept)


def fit_windows(means, sems=None, model="scale_bias", gravity=STANDARD_GRAVITY, refs=None, raw_unit="counts"):
    """Fits window means (K, 3) raw units; returns (matrix, bias, matrix_se, bias_se, residuals, notes).

    ``refs`` (K, 3) reference specific forces in m/s^2, or None for the norm-only fit.
    AccCalibrationError (one line) when the windows cannot support the model.

    Parameters
    ----------
    means : array_like, shape (K, 3)
        Mean reading of each still window, raw units (counts or m/s^2).
    sems : array_like, shape (K, 3), optional
        Standard errors of those means, raw units; zeros when None.
    model : {"scale_bias", "full"}, optional
        Diagonal matrix and bias (6 parameters), or a full matrix (9, lower-triangular, or 12 with ``refs``).
    gravity : float, optional
        Gravity's magnitude, m/s^2, that each window's specific force must have without ``refs``.
    refs : array_like, shape (K, 3), optional
        Reference specific force of each window, m/s^2, sensor axes.
    raw_unit : str, optional
        The readings' unit, for messages.

    Returns
    -------
    tuple
        (matrix (3, 3) m/s^2 per raw unit, bias (3,) raw units, matrix_se (3, 3), bias_se (3,),
        residuals (K,) m/s^2, notes (list of str), distinct orientations (int)).

    Raises
    ------
    AccCalibrationError
        For an unknown model, non-finite means, too few or too alike orientations.
    """
    from scipy.optimize import least_squares

    means = np.asarray(means, float)
    sems = np.zeros_like(means) if sems is None else np.asarray(sems, float)
    referenced = refs is not None
    if model not in MODELS:
        raise AccCalibrationError(f"unknown model {model!r}: one of {', '.join(MODELS)}")
    if not np.all(np.isfinite(means)):
        raise AccCalibrationError("a window mean is not finite (NaN in the log?)")
    n_par = 6 if model == "scale_bias" else (12 if referenced else 9)
    need = 6 if (model == "scale_bias" or referenced) else 9
    # Per axis the first guess: half the spread of the means is g * k, their middle the bias.
    lo, hi = means.min(axis=0), means.max(axis=0)
    half = (hi - lo) / 2.0
    if len(means) and half.max() > 0 and np.any(half < 0.3 * half.max()):
        axis = "xyz"[int(np.argmin(half))]
        raise AccCalibrationError(f"the orientations do not span: the {axis} axis barely changes between the "
                                  f"{len(means)} windows (turn the sensor so each axis points up and down)")
    centred = means - (lo + hi) / 2.0
    with np.errstate(invalid="ignore", divide="ignore"):
        dirs = centred / np.linalg.norm(centred, axis=1, keepdims=True)
    distinct = _distinct(dirs[np.all(np.isfinite(dirs), axis=1)])
    if len(means) < need or distinct < need:
        raise AccCalibrationError(f"too few orientations for the {model} model"
                                  f"{' with references' if referenced else ''}: {distinct} distinct "
                                  f"({len(means)} still windows), it needs at least {need}")
    m0 = np.diag(gravity / half)
    p0 = _pack(m0, (lo + hi) / 2.0, model, referenced)

    def resid(p):
        m, b = _unpack(p, model, referenced)
        f = (means - b) @ m.T
        if referenced:
            return (f - refs).ravel()
        return np.linalg.norm(f, axis=1) - gravity

    sol = least_squares(resid, p0, x_scale="jac", method="lm" if resid(p0).size >= n_par else "trf")
    m, b = _unpack(sol.x, model, referenced)
    r = sol.fun
    jac = sol.jac
    if np.linalg.matrix_rank(jac, tol=1e-9 * np.abs(jac).max()) < n_par:
        raise AccCalibrationError(f"the orientations do not determine the {model} model's {n_par} parameters "
                                  "(too alike; add windows with other axes up)")
    notes = []
    dof = r.size - n_par
    # Measurement noise of each residual from the windows' standard errors, for small dof.
    noise = np.mean(((sems @ np.abs(m).T) ** 2).sum(axis=1) / (3 if referenced else 1))
    if dof > 0:
        s2 = float(r @ r) / dof
    else:
        s2 = float(noise)
        notes.append("as many equations as parameters: standard errors from the windows' noise only")
    cov = s2 * np.linalg.pinv(jac.T @ jac)
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    m_se, b_se = _unpack(se, model, referenced)
    per = np.linalg.norm(r.reshape(-1, 3), axis=1) if referenced else r
    return m, b, m_se, b_se, per, notes, distinct


def calibrate(records, model="scale_bias", *, gravity_mps2=None, min_duration_s=1.0, acc_tol=None, gyro_tol=None,
              settle_s=0.2, use_reference=True) -> AccCalibration:
    """Finds still windows in each record and fits ``model``; AccCalibrationError (one line) for bad data.

    Parameters
    ----------
    records : AccRecord or iterable of AccRecord
        The logs, all with readings in the same raw unit.
    model : {"scale_bias", "full"}, optional
        The model to fit (see :func:`fit_windows`).
    gravity_mps2 : float, optional
        Gravity's magnitude, m/s^2; by default the logs' own if they agree, else standard gravity.
    min_duration_s : float, optional
        Shortest still window, s.
    acc_tol, gyro_tol : float, optional
        Largest moving standard deviation of a still window, in the accelerometer's and gyro's raw units;
        defaults by unit.
    settle_s : float, optional
        Margin cut from each end of a window, s.
    use_reference : bool, optional
        Fit the full model to the logs' reference specific forces when every window has one.

    Returns
    -------
    AccCalibration
        Matrix and bias with standard errors, the windows, residuals (m/s^2) and notes.

    Raises
    ------
    AccCalibrationError
        For no logs, an unknown model, mixed units, no still window or a fit the windows cannot support.
    """
    records = [records] if isinstance(records, AccRecord) else list(records)
    if not records:
        raise AccCalibrationError("no logs given")
    if model not in MODELS:
        raise AccCalibrationError(f"unknown model {model!r}: one of {', '.join(MODELS)}")
    units = sorted({r.raw_unit for r in records})
    if len(units) > 1:
        raise AccCalibrationError(f"mixed units: the logs' readings are in {' and '.join(units)}")
    windows = tuple(w for r in records for w in find_windows(r, min_duration_s, acc_tol, gyro_tol, settle_s))
    if not windows:
        raise AccCalibrationError(f"too few still windows: none found (the readings are never still for "
                                  f"{min_duration_s:g} s)")
    if gravity_mps2 is None:
        gs = {r.gravity_mps2 for r in records if r.gravity_mps2 is not None}
        gravity_mps2 = gs.pop() if len(gs) == 1 else STANDARD_GRAVITY
    refs = None
    if use_reference and model == "full" and all(w.ref_mps2 is not None for w in windows):
        refs = np.array([w.ref_mps2 for w in windows])
    means = np.array([w.raw_mean for w in windows])
    sems = np.array([w.raw_sem for w in windows])
    m, b, m_se, b_se, per, notes, distinct = fit_windows(means, sems, model, gravity_mps2, refs, units[0])
    n_par = 6 if model == "scale_bias" else (12 if refs is not None else 9)
    if model == "scale_bias":
        notes.append("scale_bias model: cross-axis terms are not modelled; the residuals include them")
    elif refs is None:
        notes.append("full model without reference orientations: matrix lower-triangular (Tedaldi), "
                     "the sensor's x axis and xy plane define the frame")
    return AccCalibration(model=model, raw_unit=units[0], parameters=n_par, referenced=refs is not None,
                          bias=b, bias_se=b_se, matrix=m, matrix_se=m_se, windows=windows, residuals_mps2=per,
                          residual_rms_mps2=float(np.sqrt(np.mean(per ** 2))),
                          residual_max_mps2=float(np.max(np.abs(per))), gravity_mps2=float(gravity_mps2),
                          orientations=distinct, notes=tuple(notes))


def apply_calibration(cal: AccCalibration, raw) -> np.ndarray:
    """Specific force (N, 3) m/s^2 from readings (N, 3) raw units, as the firmware applies ``cal``.

    Parameters
    ----------
    cal : AccCalibration
        The calibration: ``matrix`` (3, 3) m/s^2 per raw unit and ``bias`` (3,) raw units.
    raw : array_like, shape (N, 3) or (3,)
        Accelerometer readings, in ``cal.raw_unit``.

    Returns
    -------
    numpy.ndarray, shape (N, 3)
        Specific force, m/s^2, sensor axes: matrix @ (raw - bias).
    """
    return (np.atleast_2d(np.asarray(raw, float)) - cal.bias) @ cal.matrix.T
