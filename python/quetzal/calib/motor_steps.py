"""First-order step responses of the motor characterisation: the holds of a timed log, a
dead-time first-order fit to each duty step, and the steady points the holds give.

Pure functions over numpy arrays (shapes (N,) unless stated); :mod:`quetzal.calib.motors` puts
them together per motor. Duty in %, rotor speed in rpm, time s.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StepFit:
    """One duty step of a timed log: ``rpm = to + (from − to)·exp(−(t − t_step − delay)/tau)``."""

    t_step_s: float
    duty_from_pct: float
    duty_to_pct: float
    rpm_from: float
    rpm_to: float
    direction: str       # "up" (spin-up) or "down" (spin-down)
    tau_s: float
    tau_se_s: float      # inf when the samples cannot resolve it
    delay_s: float
    rms_rpm: float
    n: int
    from_rest: bool      # started below the spin threshold (the ESC's start-up sequence)


_TAIL = 0.4  # the last 40 % of a hold is its settled part


def holds(duty_pct: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges [a, b) over which the commanded duty stays constant, in order.

    Parameters
    ----------
    duty_pct : array_like, shape (N,)
        Commanded duty of each sample, %.

    Returns
    -------
    list of (int, int)
        Sample index ranges [a, b), covering 0..N.
    """
    change = np.flatnonzero(np.abs(np.diff(np.asarray(duty_pct, float))) > 1e-9) + 1
    edges = np.concatenate([[0], change, [len(duty_pct)]])
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]


def tail(a: int, b: int) -> slice:
    """The settled part of hold [a, b): its last 40 %, at least one sample.

    Parameters
    ----------
    a, b : int
        The hold's sample index range [a, b).

    Returns
    -------
    slice
        The indices of its settled tail.
    """
    return slice(min(b - 1, a + int(math.floor((1.0 - _TAIL) * (b - a)))), b)


def _first_order(t, r0, r1, tau, delay, t0):
    s = np.clip(t - t0 - delay, 0.0, None)
    return r1 + (r0 - r1) * np.exp(-s / tau)


def fit_step(t: np.ndarray, rpm: np.ndarray, n_before: int, duty_from: float, duty_to: float,
             min_change_rpm: float, threshold_rpm: float) -> StepFit | None:
    """A first-order response with dead time to one duty step.

    ``t``/``rpm`` hold ``n_before`` samples of the previous hold and then the new hold; the
    step is taken at the last sample before it, and the dead time (>= 0) absorbs where the
    command fell between samples and the ESC's frame latency. None when rpm moves less than
    ``min_change_rpm`` or fewer than 4 samples follow the step.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times, s.
    rpm : array_like, shape (N,)
        Rotor speed, rpm.
    n_before : int
        How many leading samples belong to the previous hold.
    duty_from, duty_to : float
        Duty before and after the step, %.
    min_change_rpm : float
        Smallest speed change fitted, rpm.
    threshold_rpm : float
        Spin threshold, rpm: a step from below it is flagged as a start.

    Returns
    -------
    StepFit or None
        Step time (s), duties (%), speeds before and after (rpm), direction, time constant and its
        standard error (s), dead time (s), rms residual (rpm) and sample count.
    """
    from scipy.optimize import curve_fit

    t, rpm = np.asarray(t, float), np.asarray(rpm, float)
    t0 = t[n_before - 1]
    post = t > t0
    span = t[-1] - t0
    if post.sum() < 4 or span <= 0:
        return None
    r0 = float(rpm[:n_before].mean())
    settled = rpm[tail(n_before, len(t))]
    r1 = float(settled.mean())
    if abs(r1 - r0) < min_change_rpm:
        return None
    frac = (rpm[post] - r0) / (r1 - r0)
    crossed = np.flatnonzero(frac >= 1.0 - math.exp(-1.0))
    dt = float(np.median(np.diff(t)))
    tau0 = max(float(t[post][crossed[0]] - t0) if crossed.size else span / 3.0, dt / 2.0)
    lower, upper = [-np.inf, -np.inf, 1e-6, 0.0], [np.inf, np.inf, 10.0 * span, 0.5 * span]
    guess = [r0, r1, min(tau0, 5.0 * span), 0.0]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # an unresolvable tau shows as an infinite se
            p, cov = curve_fit(lambda tt, a, b, c, d: _first_order(tt, a, b, c, d, t0), t, rpm, p0=guess,
                               bounds=(lower, upper), method="trf", x_scale=[abs(r1 - r0), abs(r1 - r0), tau0, tau0],
                               max_nfev=2000)
    except (RuntimeError, ValueError):
        return None
    tau_var = cov[2, 2] if np.all(np.isfinite(cov)) else math.inf
    resid = rpm - _first_order(t, *p, t0)
    return StepFit(float(t0), float(duty_from), float(duty_to), float(p[0]), float(p[1]),
                   "up" if p[1] > p[0] else "down", float(p[2]), math.sqrt(tau_var) if tau_var >= 0 else math.inf,
                   float(p[3]), float(np.sqrt(np.mean(resid**2))), int(post.sum()), bool(p[0] < threshold_rpm))


def steady_from_log(t: np.ndarray, duty: np.ndarray, rpm: np.ndarray, threshold_rpm: float, extra=()):
    """Steady points and step fits of one motor's timed log.

    Returns (duty (H,), rpm (H,), tuple of (H,) means of each ``extra`` array over the
    settled tails, steps). A hold's rpm is the fitted final speed of its step when the step
    resolves a time constant, else the mean of its settled tail. Holds under 3 samples are skipped.

    Parameters
    ----------
    t : numpy.ndarray, shape (N,)
        Sample times, s.
    duty : numpy.ndarray, shape (N,)
        Commanded duty, %.
    rpm : numpy.ndarray, shape (N,)
        Rotor speed, rpm.
    threshold_rpm : float
        Spin threshold, rpm.
    extra : tuple of numpy.ndarray, shape (N,), optional
        Other measured quantities (thrust N, torque N m, voltage V, current A).

    Returns
    -------
    tuple
        (duty (H,) %, rpm (H,), tuple of (H,) arrays in the units of ``extra``, tuple of StepFit).
    """
    rng_rpm = float(np.nanmax(rpm) - np.nanmin(rpm)) if len(rpm) else 0.0
    out_d, out_r, out_x, steps = [], [], [[] for _ in extra], []
    ranges = holds(duty)
    for j, (a, b) in enumerate(ranges):
        if b - a < 3:
            continue
        tl = tail(a, b)
        level = float(rpm[tl].mean())
        if j > 0:
            pa, pb = ranges[j - 1]
            before = max(pa, pb - 5)
            noise = float(np.std(rpm[tl])) if b - tl.start > 1 else 0.0
            step = fit_step(t[before:b], rpm[before:b], pb - before, float(duty[pa]), float(duty[a]),
                            max(5.0 * noise, 0.01 * rng_rpm), threshold_rpm)
            if step is not None:
                steps.append(step)
                if math.isfinite(step.tau_se_s):
                    level = step.rpm_to
        out_d.append(float(duty[a]))
        out_r.append(level)
        for k, x in enumerate(extra):
            v = x[tl][np.isfinite(x[tl])]
            out_x[k].append(float(v.mean()) if v.size else math.nan)
    return np.array(out_d), np.array(out_r), tuple(np.array(x) for x in out_x), tuple(steps)
