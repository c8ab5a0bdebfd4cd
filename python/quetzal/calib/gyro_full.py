"""The full gyro error model, one linear fit over every plateau.

Per reading axis i, ``reading_i = S_i . rate + b_i [+ G_i . f] [+ sum_k c_ik (T - T0)^k]``:
scale and cross-axis terms S (3 x 3, raw units per deg/s), bias b (raw units),
optionally g-sensitivity G (raw units per m/s^2 of specific force f) and a
temperature polynomial of the bias (degree chosen on the rest plateaus). The
three reading axes share one design matrix.

Given the samples, the bias may wander (:mod:`quetzal.calib.gyro_drift`: a
random walk from each log's start plus a turn-on offset per log, fitted by
generalised least squares on block means, the variances by REML); G is then
kept only when significant. Without them the bias is constant and the fit is
ordinary least squares on the plateau means, standard errors s_i^2 (X'X)^-1
with s_i^2 = RSS_i / (K - p).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from quetzal.calib.gyro_drift import BLOCK_S, fit_gls, make_blocks
from quetzal.calib.gyro_plateaus import AXES, GyroCalibrationError

__all__ = ["FullFit", "fit_full", "MAX_TEMP_DEGREE"]

MAX_TEMP_DEGREE = 3
RANK_TOL = 1e-9       # on the singular values of the column-normalised design
G_RANK_TOL = 1e-2     # orientations must differ by more than an accelerometer's noise
TEMP_P_VALUE = 0.01   # a higher degree must explain the rest biases at this significance
G_P_VALUE = 0.01      # with the drift model, G must differ from zero at this significance (Wald)


@dataclass(frozen=True, eq=False)
class FullFit:
    """Parameters and standard errors; ``s_cov`` (9, 9) is the covariance of S.ravel()."""

    s: np.ndarray
    s_se: np.ndarray
    s_cov: np.ndarray
    b: np.ndarray
    b_se: np.ndarray
    g: np.ndarray | None
    g_se: np.ndarray | None
    temp_degree: int
    temp_ref_c: float
    temp_coeffs: np.ndarray
    temp_coeffs_se: np.ndarray
    used: np.ndarray
    dof: int
    notes: tuple
    drift: np.ndarray | None = None  # (K, 3) the bias drift (u + w) over each plateau, raw units; 0 for "off"


def _rank(x: np.ndarray, tol: float = RANK_TOL) -> int:
    scale = np.abs(x).max(axis=0)
    sv = np.linalg.svd(x / np.where(scale > 0, scale, 1.0), compute_uv=False)  # a zero column stays zero
    return int(np.sum(sv > tol * sv[0])) if sv[0] > 0 else 0


def _turned(plateaus) -> str:
    kinds = sorted({p.kind for p in plateaus if p.kind != "rest"})
    return " and ".join(kinds) if kinds else "no axis"


def fit_full(plateaus, temp_degree="auto", g_sensitivity: str = "auto", min_temp_span_c: float = 2.0,
             samples=None, owner=None, block_s: float = BLOCK_S) -> FullFit:
    """Fits the full model to ``plateaus`` (saturated ones left out).

    ``g_sensitivity``: "auto" fits G when every plateau has a specific force and
    the orientations allow it (four or more, not coplanar), "on" requires it,
    "off" skips it. ``temp_degree``: "auto" (chosen on the rest plateaus when
    their temperatures span at least ``min_temp_span_c``) or 0..3.
    ``samples`` (the records) and ``owner`` (each plateau's index into them)
    select the wandering-bias fit on blocks of about ``block_s``; with
    ``samples`` None the bias is constant (and G, if possible, always fitted).

    Parameters
    ----------
    plateaus : sequence of Plateau
        From :func:`~quetzal.calib.gyro_plateaus.find_plateaus`, of one or more logs.
    temp_degree : "auto" or int
        The bias temperature polynomial's degree, 0..3.
    g_sensitivity : {"auto", "on", "off"}
        Whether to fit the g-sensitivity G (readings per m/s^2).
    min_temp_span_c : float
        The temperature span, deg C, below which "auto" fits no temperature term.
    samples : sequence of GyroRecord, optional
        The records, for the wandering-bias fit; None: a constant bias.
    owner : sequence of int, optional
        Each plateau's index into ``samples``.
    block_s : float
        The length of the wandering-bias fit's blocks, s.

    Returns
    -------
    FullFit
        S (3, 3) readings per deg/s, b (3,) readings, G (3, 3) or None, the temperature
        coefficients, with standard errors, the plateaus used and the degrees of freedom.

    Raises
    ------
    GyroCalibrationError
        When the plateaus cannot determine the model (too few, or orientations that do not span it).
    """
    if g_sensitivity not in ("auto", "on", "off"):
        raise GyroCalibrationError(f"g_sensitivity must be auto, on or off, got {g_sensitivity!r}")
    if temp_degree != "auto" and temp_degree not in range(MAX_TEMP_DEGREE + 1):
        raise GyroCalibrationError(f"the temperature degree must be auto or 0..{MAX_TEMP_DEGREE}, got {temp_degree!r}")
    used = np.array([not p.saturated for p in plateaus])
    pts = [p for p in plateaus if not p.saturated]
    notes = []
    rate = np.array([p.ref_dps for p in pts]).reshape(-1, 3)
    y = np.array([p.raw_mean for p in pts]).reshape(-1, 3)
    if _rank(rate) < 3:
        raise GyroCalibrationError(f"the full model needs turning about all three axes; the data turns about "
                                   f"{_turned(pts)} only (use --model paper, or give one log per axis)")
    ones = np.ones((len(pts), 1))
    if _rank(np.hstack([rate, ones])) < 4:
        raise GyroCalibrationError("cannot separate the bias from the scale factors: add rest plateaus or a "
                                   "second rate about each axis")
    one_way = [a for i, a in enumerate(AXES) if not (np.any(rate[:, i] > 0) and np.any(rate[:, i] < 0))]
    if one_way:
        notes.append(f"turning in one direction only about {', '.join(one_way)}: both directions average out "
                     "effects the model does not have (scale asymmetry, g-dependence)")
    blocks = [rate, ones]
    force = None
    if g_sensitivity != "off":
        reason = None
        if any(p.force_mps2 is None for p in pts):
            reason = "the log has no specific force (acc_x/y/z columns, or a simulator log's table orientation)"
        else:
            force = np.array([p.force_mps2 for p in pts])
            if _rank(np.hstack([rate, ones, force]), G_RANK_TOL) < 7:
                n = len({tuple(np.round(f / np.linalg.norm(f), 1)) for f in force if np.linalg.norm(f) > 0})
                reason = (f"the plateaus have {n} orientation(s) of gravity; the g-sensitivity is inseparable from "
                          "the bias unless there are four or more, not in one plane (e.g. each axis up and down)")
                force = None
        if reason and g_sensitivity == "on":
            raise GyroCalibrationError(f"cannot fit the g-sensitivity: {reason}")
        if reason:
            notes.append(f"g-sensitivity not fitted: {reason}")
        else:
            blocks.append(force)
    degree, t_ref, note = _temperature_degree(pts, temp_degree, force, min_temp_span_c)
    if note:
        notes.append(note)
    if degree:
        dt = np.array([p.temp_c for p in pts]) - t_ref
        temp_cols = dt[:, None] ** np.arange(1, degree + 1)
        if _rank(np.hstack([*blocks, temp_cols])) < sum(b.shape[1] for b in blocks) + degree:
            if temp_degree != "auto":
                raise GyroCalibrationError("the temperature cannot be separated from the rates: it changes "
                                           "together with them")
            notes.append("temperature model dropped: the temperature changes together with the rates")
            degree = 0
        else:
            blocks.append(temp_cols)
    x = np.hstack(blocks)
    k, p = x.shape
    if k < p + 1:
        raise GyroCalibrationError(f"too few plateaus: {k} usable, the full model with {p} unknowns per axis "
                                   f"needs at least {p + 1}")
    use_g = force is not None
    drift = np.zeros(y.shape)
    if samples is None:
        theta, cov = _ols(x, y)
    else:
        data = make_blocks([(owner[j], samples[owner[j]], j, plateaus[j]) for j in np.flatnonzero(used)], block_s)

        def design(g):
            cols = [data.ref, np.ones((len(data.n), 1))] + ([data.force] if g else [])
            return np.hstack(cols + ([(data.temp[:, None] - t_ref) ** np.arange(1, degree + 1)] if degree else []))

        gls = fit_gls(design(use_g), data)
        if use_g and g_sensitivity == "auto":
            # Fit G only when the data show one: with a wandering bias, per-run offsets would otherwise pass for it.
            g_cov = gls.cov[:, 4:7, 4:7]
            wald = [float(gls.theta[4:7, i] @ np.linalg.solve(g_cov[i], gls.theta[4:7, i])) for i in range(3)]
            pval = stats.chi2.sf(wald, 3)
            if np.all(pval >= G_P_VALUE):
                use_g = False
                notes.append(f"g-sensitivity not fitted: not significant (Wald p = "
                             f"{', '.join(f'{v:.2g}' for v in pval)} for x, y, z; it needs p < {G_P_VALUE:g})")
                gls = fit_gls(design(False), data)
        theta, cov = gls.theta, gls.cov
        drift = _plateau_means(gls.random, data, len(plateaus))[used]
        notes.append(_drift_note(gls, theta[:3].T))
    se = np.sqrt(np.array([np.diag(c) for c in cov])).T  # (p, 3): column i is reading axis i
    # A reading that does not follow any rate beyond its noise would make inv(S) garbage, not an error.
    with np.errstate(divide="ignore", invalid="ignore"):
        follows = np.nanmax(np.where(se[:3] > 0, np.abs(theta[:3]) / se[:3], np.inf), axis=0) > 5.0
    follows &= np.abs(theta[:3]).max(axis=0) > 1e-9 * np.abs(theta[:3]).max()
    if not follows.all() or np.linalg.cond(theta[:3]) > 1e8:
        dead = [AXES[i] for i in range(3) if not follows[i]]
        which = f"the {' and '.join(dead)} reading does" if dead else "the readings do"
        raise GyroCalibrationError(f"{which} not follow the rate (a dead or disconnected sensor?): the scale "
                                   "matrix cannot be inverted")
    s_cov = np.zeros((9, 9))
    for i in range(3):  # reading axes are fitted separately: no covariance between rows of S
        s_cov[3 * i:3 * i + 3, 3 * i:3 * i + 3] = cov[i][:3, :3]
    g_slice = slice(4, 7) if use_g else slice(4, 4)
    t_slice = slice(g_slice.stop, g_slice.stop + degree)
    full_drift = np.zeros((len(plateaus), 3))
    full_drift[used] = drift
    return FullFit(
        s=theta[:3].T.copy(), s_se=se[:3].T.copy(), s_cov=s_cov, b=theta[3].copy(), b_se=se[3].copy(),
        g=theta[g_slice].T.copy() if use_g else None, g_se=se[g_slice].T.copy() if use_g else None,
        temp_degree=degree, temp_ref_c=t_ref if degree else float("nan"), temp_coeffs=theta[t_slice].T.copy(),
        temp_coeffs_se=se[t_slice].T.copy(), used=used, dof=k - p, notes=tuple(notes), drift=full_drift)


def _ols(x, y):
    """Ordinary least squares, the same design for the three reading axes: theta (p, 3), cov (3, p, p)."""
    k, p = x.shape
    norm = np.linalg.norm(x, axis=0)
    theta, *_ = np.linalg.lstsq(x / norm, y, rcond=None)
    theta /= norm[:, None]
    resid = y - x @ theta
    s2 = np.sum(resid**2, axis=0) / (k - p)
    xtx_inv = np.linalg.inv((x / norm).T @ (x / norm)) / np.outer(norm, norm)
    return theta, s2[:, None, None] * xtx_inv


def _plateau_means(values, data, count):
    """(count, 3): the sample-weighted mean of per-block ``values`` over each plateau's blocks."""
    out = np.zeros((count, 3))
    weight = np.bincount(data.plateau, weights=data.n, minlength=count)
    for i in range(3):
        out[:, i] = np.bincount(data.plateau, weights=data.n * values[:, i], minlength=count)
    return out / np.where(weight > 0, weight, 1.0)[:, None]


def _drift_note(gls, s):
    per_rate = 1.0 / np.abs(np.diag(s))  # raw units to deg/s of rate on each axis
    fmt = lambda v: ", ".join(f"{x:.3g}" for x in v)  # noqa: E731
    return ("bias model (REML, x, y, z, in deg/s of rate): white noise " f"{fmt(np.sqrt(gls.sigma2) * per_rate)} "
            f"per sample, random walk {fmt(np.sqrt(gls.q2) * per_rate)} per sqrt(s), turn-on spread between logs "
            f"{fmt(np.sqrt(gls.tau2) * per_rate)}; bias = the turn-on bias at each log's first sample")


def _temperature_degree(pts, request, force, min_span_c) -> tuple[int, float, str | None]:
    """(degree, reference temperature, note): the polynomial degree of bias against temperature."""
    if request == 0:
        return 0, float("nan"), None
    temps = np.array([p.temp_c for p in pts])
    if not np.all(np.isfinite(temps)):
        if request != "auto":
            raise GyroCalibrationError(f"a temperature polynomial of degree {request} needs a temp_c column")
        return 0, float("nan"), None
    t_ref = round(float(temps.mean()), 1)
    if request != "auto":
        return int(request), t_ref, f"temperature polynomial of degree {request} (as asked), about {t_ref:g} C"
    rest = [i for i, p in enumerate(pts) if p.kind == "rest"]
    span = float(np.ptp(temps[rest])) if rest else 0.0
    if len(rest) < 3 or span < min_span_c:
        return 0, float("nan"), (f"no temperature model: {len(rest)} rest plateau(s) spanning {span:.1f} C "
                                 f"(it needs 3 or more spanning at least {min_span_c:g} C)")
    y = np.array([pts[i].raw_mean for i in rest])
    dt = temps[rest] - t_ref
    base = [np.ones((len(rest), 1))] + ([force[rest]] if force is not None else [])

    def rss(d):
        x = np.hstack([*base, dt[:, None] ** np.arange(1, d + 1)])
        theta, *_ = np.linalg.lstsq(x, y, rcond=None)
        return np.sum((y - x @ theta) ** 2, axis=0), x.shape[1]

    # Backward elimination: from the highest degree the data allow, drop the top term while it explains
    # nothing significant. (Forward steps would stop early when a strong T^2 leaves T alone unconvincing.)
    distinct = len(np.unique(np.round(dt, 2)))
    degree = MAX_TEMP_DEGREE
    while degree > 0 and (distinct < degree + 1 or len(rest) - sum(b.shape[1] for b in base) - degree < 1):
        degree -= 1
    while degree > 0:
        (r_lo, _), (r_hi, p_hi) = rss(degree - 1), rss(degree)
        dof = len(rest) - p_hi
        tiny = 1e-24 * max(1.0, float(np.max(y**2)))
        with np.errstate(divide="ignore", invalid="ignore"):
            pval = np.where(r_hi > tiny, stats.f.sf((r_lo - r_hi) / (r_hi / dof), 1, dof),
                            np.where(r_lo > tiny, 0.0, 1.0))
        if np.any(pval < TEMP_P_VALUE):
            break
        degree -= 1
    return degree, t_ref, (f"temperature polynomial of degree {degree} chosen on {len(rest)} rest plateaus spanning "
                           f"{span:.1f} C (backward F-tests, p < {TEMP_P_VALUE:g}), about {t_ref:g} C")
