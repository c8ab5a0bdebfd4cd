"""The C calls behind each method: one batch call per log, and the result they fill.

Inputs arrive checked (:mod:`quetzal.attitude` checks the log, :mod:`.settings` the settings):
gyr and acc as (N, 3) float32, the rate as a positive float.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from quetzal.attitude.settings import _RATES, PaperSettings, QuetzalSettings
from quetzal.core import as_c_array, empty_rows, ffi, lib
from quetzal.kinematics import SingularPitchError


@dataclass(frozen=True)
class AttitudeResult:
    """Everything Quetzal's estimator reports after each sample of a log (:func:`estimate_full`).

    The arrays are read-only; row k describes the state after sample k.

    Attributes
    ----------
    q : numpy.ndarray, shape (N, 4)
        Body-to-NED quaternions [w, x, y, z], float64 (computed in float32); the heading
        has an arbitrary constant offset.
    euler : numpy.ndarray, shape (N, 3)
        3-2-1 angles [psi, theta, phi] of ``q``, rad (:func:`quetzal.kinematics.quat_to_euler`).
    bias : numpy.ndarray, shape (N, 3)
        Gyro bias estimate, rad/s, body axes: the estimator integrates ``gyr - bias``.
    rest : numpy.ndarray of bool, shape (N,)
        The rest detector holds (the bias is then learnt with ``bias_tau_rest_s``).
    converged : numpy.ndarray of bool, shape (N,)
        The estimate has had accelerometer fixes for at least 2 ``tau_acc_s``.
    rejected_gyro : numpy.ndarray of bool, shape (N,)
        This gyro sample was not integrated (NaN or saturated).
    rejected_acc : numpy.ndarray of bool, shape (N,)
        This accelerometer sample was not used (NaN, zero or absurd).
    rate_hz : float
        The log's sample rate, Hz.
    settings : QuetzalSettings
        The settings the estimator ran with.
    """

    q: np.ndarray
    euler: np.ndarray
    bias: np.ndarray
    rest: np.ndarray
    converged: np.ndarray
    rejected_gyro: np.ndarray
    rejected_acc: np.ndarray
    rate_hz: float
    settings: QuetzalSettings

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                value.setflags(write=False)


def _run_paper_c(gyr: np.ndarray, dt_s: float, s: PaperSettings, want_euler: bool):
    """One qz_batch_paper_attitude call; returns (q (N,4), euler (N,3) or None, refused count)."""
    c = ffi.new("QzPaperAttitudeSettings *")
    c.step_s, c.rates = s.step_s, _RATES[s.rates]
    # A uniformly sampled log has no time jumps to guard against: admit its interval.
    c.max_dt_s = max(lib.qz_paper_attitude_default_settings().max_dt_s, dt_s)
    if lib.qz_paper_attitude_check_settings(c) != lib.QZ_OK:
        raise ValueError(f"step_s = {s.step_s} s with samples every {dt_s:.6g} s is out of the "
                         "integrator's range (at most 10000 RK4 steps per sample, 100 s between samples)")
    initial = ffi.new("QzEuler *", s.initial)[0]
    n = len(gyr)
    q = empty_rows(n, 4)
    euler = empty_rows(n, 3) if want_euler else None
    refused = lib.qz_batch_paper_attitude(c, initial, as_c_array(gyr, "QzVec3"), n, dt_s,
                                          as_c_array(q, "QzQuat"),
                                          as_c_array(euler, "QzEuler") if want_euler else ffi.NULL)
    return q, euler, int(refused)


def _first_refused(gyr: np.ndarray, dt_s: float, s: PaperSettings) -> int:
    # Only on the error path: bisect on prefixes, log2(N) extra calls, for a useful message.
    lo, hi = 0, len(gyr) - 1
    while lo < hi:
        mid = (lo + hi) // 2
        if _run_paper_c(np.ascontiguousarray(gyr[: mid + 1]), dt_s, s, False)[2]:
            hi = mid
        else:
            lo = mid + 1
    return lo


def _paper(gyr, acc, rate_hz, s: PaperSettings, want_euler: bool = False):
    if len(gyr) == 0:
        return (np.empty((0, 4)), np.empty((0, 3))) if want_euler else np.empty((0, 4))
    dt_s = 1.0 / rate_hz
    q, euler, refused = _run_paper_c(gyr, dt_s, s, want_euler)
    if refused and s.on_singular == "raise":
        first = _first_refused(gyr, dt_s, s)
        raise SingularPitchError(
            f"paper integrator: {refused} of {len(gyr)} samples reach the pitch singularity "
            f"(|theta| ~ 90 deg), first at sample {first}; pass on_singular='hold' to keep the last good attitude")
    q = q.astype(np.float64)
    return (q, euler.astype(np.float64)) if want_euler else q


# Flags of qz_batch_ahrs beyond QzAhrsFlags (qz_batch.h).
_FLAG_REST, _FLAG_CONVERGED = 4, 8


def _ahrs_refusal(s: QuetzalSettings, rate_hz: float, dt_s: float) -> str:
    # qz_ahrs_init refuses without saying why; its rate-dependent checks are the ones left.
    if not 0.0 < dt_s <= 1.0:
        return (f"rate_hz must be at least 1 Hz for method 'quetzal' (a sample period in (0, 1] s "
                f"in float32), got {rate_hz!r}")
    if np.float32(s.tau_acc_s) < np.float32(2.0) * np.float32(dt_s):
        return (f"tau_acc_s must be at least 2 sample periods (2 / rate_hz = {2.0 * dt_s:.6g} s), "
                f"got {s.tau_acc_s!r}")
    return f"qz_ahrs_init refused {s} at rate_hz = {rate_hz!r}"


def _run_quetzal(gyr: np.ndarray, acc: np.ndarray, rate_hz: float, s: QuetzalSettings, full: bool = True):
    """One qz_batch_ahrs call; returns q (N,4) float32, and bias (N,3) float32 and flags (N,) uint8
    when ``full`` (else None: the C call then skips writing them)."""
    # Start from the C defaults so a field added to the header never reaches C as zero.
    c = ffi.new("QzAhrsSettings *", lib.qz_ahrs_default_settings())
    for f in dataclasses.fields(s):
        setattr(c, f.name, getattr(s, f.name))
    dt_s = float(np.float32(1.0 / rate_hz))
    if lib.qz_ahrs_init(ffi.new("QzAhrs *"), c, dt_s) != lib.QZ_OK:
        raise ValueError(_ahrs_refusal(s, rate_hz, dt_s))
    n = len(gyr)
    q = empty_rows(n, 4)
    bias, flags = (empty_rows(n, 3), np.zeros(n, dtype=np.uint8)) if full else (None, None)
    if n:
        lib.qz_batch_ahrs(c, as_c_array(gyr, "QzVec3"), as_c_array(acc, "QzVec3"), n, dt_s, as_c_array(q, "QzQuat"),
                          as_c_array(bias, "QzVec3") if full else ffi.NULL,
                          ffi.from_buffer("uint8_t[]", flags) if full else ffi.NULL)
    return q, bias, flags


def _quetzal(gyr, acc, rate_hz, s: QuetzalSettings):
    return _run_quetzal(gyr, acc, rate_hz, s, full=False)[0].astype(np.float64)
