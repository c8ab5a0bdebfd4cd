"""The full model with a wandering bias: generalised least squares on block means, variances by REML.

A MEMS gyro's bias is not constant during a calibration: it random-walks
(``q``, raw units/sqrt(s)). Over a 150 s rate-table run the default simulated
gyro's bias moves by about 0.06 deg/s, far more than the white noise of a 30 s
plateau mean (0.009 deg/s), so a constant-bias fit to plateau means mistakes
drift for scale and cross-axis terms. The model here, per reading axis i and
log r (time tau from the log's first sample, the power-on)::

    y(t) = S_i . rate(t) + b_i [+ G_i . f] [+ temperature terms] + u_r + w_r(tau) + e(t)

``w_r`` is a Wiener process from 0 (variance q_i^2 tau), ``u_r`` a constant per
log (variance tau_i^2: the turn-on-to-turn-on repeatability, 0 if every log
starts at the same bias) and ``e`` white noise (variance sigma_i^2 per sample).
So ``b`` is the turn-on bias. The kept plateau samples are averaged in blocks of
about ``block_s``; the block means' covariance is exact for this model (a
Wiener process averaged over blocks A before B has covariance q^2 mean_A(tau)),
so generalised least squares on them is the best linear unbiased estimate given
the block means, which lose only the random walk inside one block (q^2 block_s
against sigma^2 / samples). sigma, q and tau are estimated per reading axis by
restricted maximum likelihood (REML), which does not shrink them for the
degrees of freedom spent on the fixed effects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg, optimize

__all__ = ["Blocks", "make_blocks", "GlsFit", "fit_gls", "BLOCK_S"]

BLOCK_S = 2.0
FAILED = 1e100  # the cost of variances whose covariance is not positive definite in floating point


@dataclass(frozen=True, eq=False)
class Blocks:
    """Block means of the kept plateau samples, in time order within each log.

    ``log`` (K,) index of the block's log; ``plateau`` (K,) index of its plateau;
    ``n`` (K,) samples; ``ref`` (K, 3) deg/s; ``raw`` (K, 3); ``force`` (K, 3) or
    None; ``temp`` (K,); ``c`` (K,) mean time since the log's start, s, and ``d``
    (K,) the mean of min(tau_a, tau_b) over the block's sample pairs, s (the
    Wiener covariances over q^2); ``within`` (3,) the pooled variance of single
    samples about their block means (the white level's starting value).
    """

    log: np.ndarray
    plateau: np.ndarray
    n: np.ndarray
    ref: np.ndarray
    raw: np.ndarray
    force: np.ndarray | None
    temp: np.ndarray
    c: np.ndarray
    d: np.ndarray
    within: np.ndarray


def make_blocks(items, block_s: float = BLOCK_S) -> Blocks:
    """``items``: (log index, record, plateau index, plateau) for every plateau to use, in time order per log.

    Parameters
    ----------
    items : iterable of tuple
        (log index, GyroRecord, plateau index, Plateau) per plateau.
    block_s : float, optional
        Length of a block, s; each plateau is split into blocks about this long.

    Returns
    -------
    Blocks
        Per block: log and plateau index, sample count, mean reference rate (3,) deg/s, mean reading (3,)
        raw units, mean force, temperature (deg C), mean time since the log's start (s) and the pair sum
        for the random walk; plus the within-block variance per axis.
    """
    rows = []
    for log, rec, k, p in items:
        a = int(np.searchsorted(rec.t, p.t_start_s, side="left"))
        b = int(np.searchsorted(rec.t, p.t_end_s, side="right"))
        pieces = max(1, min(b - a, int(round((p.t_end_s - p.t_start_s) / block_s))))
        for idx in np.array_split(np.arange(a, b), pieces):
            tau = rec.t[idx] - rec.t[0]
            n = len(idx)
            # sum over ordered pairs of min(tau_a, tau_b): the j-th smallest is the min of 2(n - j) + 1 pairs.
            pair = float(np.sum(tau * (2 * (n - np.arange(1, n + 1)) + 1))) / n**2
            raw = rec.raw[idx]
            rows.append((log, k, n, rec.ref_dps[idx].mean(axis=0), raw.mean(axis=0),
                         None if rec.force_mps2 is None else rec.force_mps2[idx].mean(axis=0),
                         float(rec.temp_c[idx].mean()) if rec.temp_c is not None else math.nan,
                         float(tau.mean()), pair, ((raw - raw.mean(axis=0)) ** 2).sum(axis=0)))
    n = np.array([r[2] for r in rows], float)
    ss = np.sum([r[9] for r in rows], axis=0)
    dof = float(np.sum(n - 1))
    forces = [r[5] for r in rows]
    return Blocks(log=np.array([r[0] for r in rows]), plateau=np.array([r[1] for r in rows]), n=n,
                  ref=np.array([r[3] for r in rows]), raw=np.array([r[4] for r in rows]),
                  force=None if any(f is None for f in forces) else np.array(forces),
                  temp=np.array([r[6] for r in rows]), c=np.array([r[7] for r in rows]),
                  d=np.array([r[8] for r in rows]), within=ss / dof if dof > 0 else np.zeros(3))


@dataclass(frozen=True, eq=False)
class GlsFit:
    """Per reading axis i: ``theta[:, i]`` (p,), ``cov[i]`` (p, p), the variances ``sigma2`` (per sample),
    ``q2`` (per s) and ``tau2`` (3,) in raw units squared, and ``random`` (K, 3): the best linear
    prediction of u_r + w_r on each block (the drift the fit attributes to the bias)."""

    theta: np.ndarray
    cov: np.ndarray
    sigma2: np.ndarray
    q2: np.ndarray
    tau2: np.ndarray
    random: np.ndarray


def _groups(blocks: Blocks):
    return [np.flatnonzero(blocks.log == g) for g in np.unique(blocks.log)]


def _solve(x, y, blocks, groups, lq, lt, sigma2=None, want=False):
    """-2 REML log likelihood (up to a constant) of one reading axis.

    The covariance is sigma^2 (diag(1/n) + lq C + lt J) per log, sigma^2 given or (None)
    profiled out; with ``want`` also the estimates (theta, cov, BLUP of the random part, sigma^2).
    """
    norm = np.linalg.norm(x, axis=0)
    norm[norm == 0] = 1.0
    xs = x / norm
    a = np.zeros((x.shape[1], x.shape[1]))
    v = np.zeros(x.shape[1])
    logdet, parts = 0.0, []
    for g in groups:
        c = blocks.c[g]
        rand = lq * np.minimum.outer(c, c) + lt
        rand[np.diag_indices(len(g))] = lq * blocks.d[g] + lt
        try:
            chol = linalg.cholesky(rand + np.diag(1.0 / blocks.n[g]), lower=True, check_finite=False)
        except linalg.LinAlgError:
            return FAILED, None
        xt = linalg.solve_triangular(chol, xs[g], lower=True, check_finite=False)
        yt = linalg.solve_triangular(chol, y[g], lower=True, check_finite=False)
        a += xt.T @ xt
        v += xt.T @ yt
        logdet += 2.0 * np.sum(np.log(np.diag(chol)))
        parts.append((g, chol, rand, xt, yt))
    try:
        ca = np.linalg.cholesky(a)
    except np.linalg.LinAlgError:
        return FAILED, None
    beta = np.linalg.solve(a, v)
    dof = len(y) - x.shape[1]
    # From the whitened residuals, not y'V^-1 y - v'beta: readings of ~400 counts would cancel.
    rss = float(sum(np.sum((yt - xt @ beta) ** 2) for *_, xt, yt in parts))
    if sigma2 is None:
        # A noise-free fit leaves rss = 0; any positive floor keeps the cost finite (and flat).
        sigma2 = max(rss, 1e-300) / dof
        value = dof * math.log(sigma2) + logdet + 2.0 * np.sum(np.log(np.diag(ca)))
    else:
        value = dof * math.log(sigma2) + logdet + 2.0 * np.sum(np.log(np.diag(ca))) + rss / sigma2
    if not want:
        return value, None
    theta = beta / norm
    random = np.zeros(len(y))
    for g, chol, rand, *_ in parts:  # BLUP: rand V^-1 (y - X theta); sigma^2 cancels
        random[g] = rand @ linalg.cho_solve((chol, True), y[g] - x[g] @ theta, check_finite=False)
    return value, (theta, sigma2 * np.linalg.inv(a) / np.outer(norm, norm), random, sigma2)


def fit_gls(x: np.ndarray, blocks: Blocks) -> GlsFit:
    """GLS of ``blocks.raw`` on the design ``x`` (K, p), the three variances per axis by REML.

    Parameters
    ----------
    x : numpy.ndarray, shape (K, p)
        Design matrix, one row per block.
    blocks : Blocks
        The blocks, from :func:`make_blocks`.

    Returns
    -------
    GlsFit
        Coefficients ``theta`` (p, 3) and their covariances (3, p, p); per axis the white variance
        ``sigma2``, random-walk ``q2`` and per-log offset ``tau2`` variances, and the random effects.
    """
    groups = _groups(blocks)
    span = float(np.mean([blocks.c[g].max() + 1e-9 for g in groups]))
    n_mean = float(blocks.n.mean())
    # Natural units of the two variance ratios: a block mean's white variance, per log duration for q^2.
    unit = np.array([1.0 / n_mean / span, 1.0 / n_mean])
    theta, covs, out = [], [], {"sigma2": [], "q2": [], "tau2": [], "random": []}
    for i in range(3):
        y = blocks.raw[:, i]
        # The white level is known far better from the scatter of single samples about their block
        # means (all the samples) than from the block means; without any scatter (an undithered ADC)
        # it is left to REML.
        white = float(blocks.within[i]) if blocks.within[i] > 0 else None

        def cost(p):  # used only in this iteration, so the loop's y and white are the ones meant
            return _solve(x, y, blocks, groups, *(unit * p**2), sigma2=white)[0]  # noqa: B023

        # Square roots of the ratios, not their logs, so that REML can put a variance at exactly zero.
        starts = [np.array(s) for s in ((0.0, 0.0), (1.0, 0.0), (10.0, 0.0), (1.0, 1.0))]
        best = min(starts, key=cost)
        res = optimize.minimize(cost, best, method="L-BFGS-B", bounds=[(0.0, 1e3), (0.0, 1e3)])
        p = res.x if res.fun <= cost(best) else best
        _, (th, cov, random, sigma2) = _solve(x, y, blocks, groups, *(unit * p**2), sigma2=white, want=True)
        var = (sigma2, *(sigma2 * unit * p**2))
        theta.append(th)
        covs.append(cov)
        for key, val in zip(("sigma2", "q2", "tau2", "random"), (*var, random)):
            out[key].append(val)
    return GlsFit(theta=np.array(theta).T, cov=np.array(covs), sigma2=np.array(out["sigma2"]),
                  q2=np.array(out["q2"]), tau2=np.array(out["tau2"]), random=np.array(out["random"]).T)
