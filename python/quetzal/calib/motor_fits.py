"""Fitting primitives of the motor characterisation: levels, start and saturation duty, the
rpm, square-law and thrust-curve fits. First-order step responses are in
:mod:`quetzal.calib.motor_steps` (their names are also here).

Pure functions over numpy arrays (shapes (N,) unless stated); :mod:`quetzal.calib.motors` puts
them together per motor. Duty in %, rotor speed in rpm unless a name says rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quetzal.calib.motor_steps import StepFit, fit_step, holds, steady_from_log, tail  # noqa: F401

DUTY_DECIMALS = 6  # duties equal to 1e-6 % are one level


@dataclass(frozen=True)
class PolyFit:
    """``y = c0 + c1·x (+ c2·x²)`` by least squares; ``rms`` and ``r2`` of its residuals."""

    coeffs: tuple[float, ...]
    r2: float
    rms: float
    n: int

    def __call__(self, x):
        return sum(c * np.asarray(x, dtype=float) ** i for i, c in enumerate(self.coeffs))


@dataclass(frozen=True)
class SquareLaw:
    """``y = k·ω²`` through the origin (ω in rad/s), ``se`` its standard error."""

    k: float
    se: float
    rms: float        # residual RMS, units of y
    rel_rms: float    # rms / mean |y|
    n: int


@dataclass(frozen=True)
class ThrustCurve:
    """The thrust-curve factor f of ``T = T_max·((1 − f)·u + f·u²)``, u = (d − zero)/(full − zero).

    ``zero`` is the start duty (u = 0, where PX4's PWM_MIN and ArduPilot's MOT_SPIN_MIN sit) and
    ``full`` the maximum usable duty. ``factor`` has its standard error ``se`` (delta method);
    ``thr_mdl_fac`` and ``mot_thst_expo`` are f clipped to the parameters' ranges, [0, 1] and
    [−1, 1]; ``mot_spin_min``/``mot_spin_max`` place u = 0 and 1 in the ESC's nominal range.
    """

    factor: float
    se: float
    thrust_max_n: float  # the fit at u = 1
    zero_duty_pct: float
    full_duty_pct: float
    rms_n: float
    n: int
    thr_mdl_fac: float
    mot_thst_expo: float
    mot_spin_min: float
    mot_spin_max: float


# ---------------------------------------------------------------------------------------------
# Steady-state pieces


def levels(duty_pct: np.ndarray, *values: np.ndarray):
    """Distinct duties (ascending) and the NaN-ignoring mean of each of ``values`` at each.

    Parameters
    ----------
    duty_pct : array_like, shape (N,)
        Duty of each sample, %.
    *values : array_like, shape (N,)
        Quantities measured with it (rpm, current in A, ...).

    Returns
    -------
    tuple of numpy.ndarray
        The distinct duties (L,) in %, then the mean of each of ``values`` at each, (L,) (NaN where none is finite).
    """
    key = np.round(np.asarray(duty_pct, dtype=float), DUTY_DECIMALS)
    uniq, inverse = np.unique(key, return_inverse=True)
    means = []
    for v in values:
        v = np.asarray(v, dtype=float)
        m = np.full(len(uniq), np.nan)
        for i in range(len(uniq)):
            sel = v[(inverse == i) & np.isfinite(v)]
            if sel.size:
                m[i] = sel.mean()
        means.append(m)
    return (uniq, *means)


def start_duty(duty_lv: np.ndarray, rpm_lv: np.ndarray, threshold_rpm: float):
    """Duty where rpm first exceeds ``threshold_rpm``, interpolated between the levels around it.

    Returns (duty or None, note or None): None when the motor never spins; the lowest duty,
    with a note, when it already spins there.

    Parameters
    ----------
    duty_lv : numpy.ndarray, shape (L,)
        Distinct duties, %, ascending.
    rpm_lv : numpy.ndarray, shape (L,)
        Mean rpm at each.
    threshold_rpm : float
        Speed above which the motor counts as spinning, rpm.

    Returns
    -------
    tuple of (float or None, str or None)
        The start duty in % and a note.
    """
    spin = rpm_lv > threshold_rpm
    if not spin.any():
        return None, f"never spins (rpm <= {threshold_rpm:g} at every duty tested)"
    i = int(np.argmax(spin))
    if i == 0:
        return float(duty_lv[0]), (f"already spinning at the lowest duty tested ({duty_lv[0]:g} %): "
                                   "starts at or below it")
    d0, d1, r0, r1 = duty_lv[i - 1], duty_lv[i], rpm_lv[i - 1], rpm_lv[i]
    return float(d0 + (d1 - d0) * (threshold_rpm - r0) / (r1 - r0)), None


def _hinge_sse(x, y, c, degree):
    m = np.minimum(x, c)
    basis = np.vander(m - c, degree + 1, increasing=True)  # centred on the knee: well conditioned
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return float(np.sum((basis @ coef - y) ** 2)), coef


def detect_saturation(duty_lv: np.ndarray, rpm_lv: np.ndarray, slope_ratio: float = 0.15):
    """The duty where rpm stops increasing, from the spinning levels, or None.

    Fits ``rpm = p(min(d, c))`` (p linear, quadratic from 7 levels on) for the knee c by least
    squares, with at least two levels on each side. A plateau is accepted when the levels at
    and above c rise, fitted by a line, at less than ``slope_ratio`` times the rising slope p'(c).
    Returns (c, p(c)) or None.

    Parameters
    ----------
    duty_lv : numpy.ndarray, shape (L,)
        Distinct spinning duties, %, ascending.
    rpm_lv : numpy.ndarray, shape (L,)
        Mean rpm at each.
    slope_ratio : float, optional
        Largest slope of the plateau as a fraction of the rising slope.

    Returns
    -------
    tuple of (float, float) or None
        The knee's duty in % and rpm there, or None without a plateau (or with fewer than 4 levels).
    """
    from scipy.optimize import minimize_scalar

    x, y = np.asarray(duty_lv, float), np.asarray(rpm_lv, float)
    n = len(x)
    if n < 4:
        return None
    degree = 2 if n >= 7 else 1
    best = None
    for k in range(2, n - 1):  # knee in [x[k-1], x[k]]: levels 0..k-1 rise, k..n-1 are flat
        for c in np.linspace(x[k - 1], x[k], 16):
            sse = _hinge_sse(x, y, c, degree)[0]
            if best is None or sse < best[0]:
                best = (sse, k)
    k = best[1]
    res = minimize_scalar(lambda c: _hinge_sse(x, y, c, degree)[0], bounds=(x[k - 1], x[k]), method="bounded",
                          options={"xatol": 1e-6})
    c = float(res.x)
    coef = _hinge_sse(x, y, c, degree)[1]
    rising_slope = coef[1]  # p'(c): the basis is centred on c
    flat = x >= c - 1e-9
    if flat.sum() < 2 or (~flat).sum() < 2 or rising_slope <= 0:
        return None
    flat_slope = np.polyfit(x[flat], y[flat], 1)[0]
    if flat_slope >= slope_ratio * rising_slope:
        return None
    return c, float(coef[0])


def fit_poly(x: np.ndarray, y: np.ndarray, mode: str = "auto") -> PolyFit:
    """Linear or quadratic least squares; "auto" keeps the quadratic term when an F-test
    (p < 0.01) says it explains the residual and there are at least 4 distinct x; "quadratic"
    needs 3 distinct x, else the fit is linear.

    Parameters
    ----------
    x : array_like, shape (N,)
        Abscissae (duty, %).
    y : array_like, shape (N,)
        Ordinates (rpm, N, ...).
    mode : {"auto", "linear", "quadratic"}, optional
        Degree selection.

    Returns
    -------
    PolyFit
        Coefficients in increasing powers (units of y per %^k), r^2, rms residual (unit of y) and N.
    """
    from scipy import stats

    x, y = np.asarray(x, float), np.asarray(y, float)

    def fit(deg):
        coef = np.polynomial.polynomial.polyfit(x, y, deg)
        return coef, float(np.sum((np.polynomial.polynomial.polyval(x, coef) - y) ** 2))

    distinct = len(np.unique(np.round(x, DUTY_DECIMALS)))
    sst = float(np.sum((y - y.mean()) ** 2))
    exact = 1e-24 * sst  # residuals at rounding level: the fit is exact
    coef, sse = fit(1)
    forced = mode == "quadratic" and distinct >= 3  # two levels cannot carry a curvature
    if forced or (mode == "auto" and distinct >= 4 and len(x) >= 5 and sse > exact):
        coef2, sse2 = fit(2)
        if forced or sse2 <= exact or stats.f.sf((sse - sse2) / (sse2 / (len(x) - 3)), 1,
                                                               len(x) - 3) < 0.01:
            coef, sse = coef2, sse2
    return PolyFit(tuple(float(c) for c in coef), 1.0 - sse / sst if sst > 0 else 1.0,
                   math.sqrt(sse / len(x)), len(x))


def fit_square_law(omega_rad_s: np.ndarray, y: np.ndarray) -> SquareLaw:
    """``y = k·ω²`` through the origin by least squares; se = s/√Σω⁴ with s² = SSE/(n − 1).

    Parameters
    ----------
    omega_rad_s : array_like, shape (N,)
        Rotor speeds, rad/s.
    y : array_like, shape (N,)
        Thrust (N) or torque (N m).

    Returns
    -------
    SquareLaw
        k (N s^2 or N m s^2), its standard error, the rms residual (unit of y), the relative rms and N.
    """
    x = np.asarray(omega_rad_s, float) ** 2
    y = np.asarray(y, float)
    sxx = float(np.sum(x * x))
    k = float(np.sum(x * y) / sxx)
    sse = float(np.sum((y - k * x) ** 2))
    se = math.sqrt(sse / (len(x) - 1) / sxx) if len(x) > 1 else math.inf
    rms = math.sqrt(sse / len(x))
    return SquareLaw(k, se, rms, rms / float(np.mean(np.abs(y))), len(x))


def fit_thrust_curve(duty_pct: np.ndarray, thrust_n: np.ndarray, zero_duty_pct: float, full_duty_pct: float,
                     esc_min_duty_pct: float, esc_max_duty_pct: float) -> ThrustCurve | None:
    """The PX4/ArduPilot thrust-curve factor: ``T = A·u + B·u²`` by least squares, f = B/(A + B).

    Fitting A and B rather than normalising by the largest measured thrust keeps that one
    noisy point from setting the scale. None when A + B <= 0 (thrust not rising).

    Parameters
    ----------
    duty_pct : array_like, shape (N,)
        Duties, %.
    thrust_n : array_like, shape (N,)
        Thrust at each, N.
    zero_duty_pct, full_duty_pct : float
        Duties taken as u = 0 (the start) and u = 1 (full), %.
    esc_min_duty_pct, esc_max_duty_pct : float
        The ESC's duty range, %, for the normalised start and full points.

    Returns
    -------
    ThrustCurve or None
        The factor f and its standard error, A + B (N), the duty range (%), the rms residual (N), N,
        f clipped for PX4 ([0, 1]) and ArduPilot ([-1, 1]) and the start and full points as fractions
        of the ESC range; None when thrust does not rise.
    """
    u = (np.asarray(duty_pct, float) - zero_duty_pct) / (full_duty_pct - zero_duty_pct)
    t = np.asarray(thrust_n, float)
    basis = np.column_stack([u, u * u])
    (a, b), *_ = np.linalg.lstsq(basis, t, rcond=None)
    if a + b <= 0:
        return None
    sse = float(np.sum((basis @ [a, b] - t) ** 2))
    factor = b / (a + b)
    se = math.nan
    if len(t) > 2:
        cov = sse / (len(t) - 2) * np.linalg.inv(basis.T @ basis)
        grad = np.array([-b, a]) / (a + b) ** 2  # d f / d(A, B)
        se = math.sqrt(float(grad @ cov @ grad))
    span = esc_max_duty_pct - esc_min_duty_pct
    return ThrustCurve(float(factor), se, float(a + b), float(zero_duty_pct), float(full_duty_pct),
                       math.sqrt(sse / len(t)), len(t), float(np.clip(factor, 0.0, 1.0)),
                       float(np.clip(factor, -1.0, 1.0)), float((zero_duty_pct - esc_min_duty_pct) / span),
                       float((full_duty_pct - esc_min_duty_pct) / span))


def solve_poly(fit: PolyFit, y: float, lo: float, hi: float) -> float | None:
    """The smallest x in [lo, hi] with fit(x) = y, or None.

    Parameters
    ----------
    fit : PolyFit
        A polynomial fit.
    y : float
        The value sought, in the fit's unit.
    lo, hi : float
        The interval searched, in the unit of x.

    Returns
    -------
    float or None
        The smallest real root in [lo, hi], or None.
    """
    coeffs = np.array(fit.coeffs, dtype=float)
    coeffs[0] -= y
    roots = np.polynomial.polynomial.polyroots(coeffs)
    ok = [r.real for r in np.atleast_1d(roots) if abs(r.imag) < 1e-9 and lo - 1e-9 <= r.real <= hi + 1e-9]
    return min(ok) if ok else None
