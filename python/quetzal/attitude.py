"""Attitude estimation over whole IMU logs, one C call per log.

:func:`estimate` is the single entry point: it picks an estimator from a small
registry of methods, checks the log and the method's settings, and returns
body-to-NED quaternions. Each method has a frozen settings dataclass; its field
names are the keyword settings :func:`estimate` accepts.

Methods
-------
``"quetzal"`` (the default)
    Quetzal's gyro + accelerometer estimator (``qz_ahrs.h``, run by
    ``qz_batch_ahrs``): exact gyro integration, the accelerometer low-pass
    filtered in an almost-inertial frame, a yaw-free inclination correction,
    gyro bias estimation at rest and in motion, rejection of bad samples.
    Settings: :class:`QuetzalSettings`; the whole output (Euler angles, bias,
    rest and health flags) comes from :func:`estimate_full`. The heading has an
    arbitrary offset (no magnetometer). See docs/attitude.md.
``"paper"``
    The paper's §III integrator: 3-2-1 Euler angles from the gyros alone by RK4
    on (1.9) (``qz_batch_paper_attitude``). It drifts with the gyro bias and is
    kept as the reference method. The accelerometer is not used. Its Euler
    angles are available from :func:`paper_euler`.

Sample timing: sample k of a log taken at ``rate_hz`` is integrated over the
interval 1/rate_hz that ends at it, so (``"paper"``) ``initial`` is the attitude
one sample interval before the first sample and row k of the result is the
attitude at sample k. ``"quetzal"`` takes its initial inclination from the first
usable accelerometer sample.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from quetzal.core import as_c_array, empty_rows, ffi, float32_rows, lib
from quetzal.kinematics import SingularPitchError, quat_to_euler

__all__ = ["estimate", "estimate_full", "paper_euler", "methods", "QuetzalSettings", "AttitudeResult",
           "PaperSettings", "SingularPitchError", "DEFAULT_METHOD"]

_RATES = {"hold": lib.QZ_RK4_HOLD, "linear": lib.QZ_RK4_LINEAR}
_ON_SINGULAR = ("raise", "hold")


@dataclass(frozen=True)
class PaperSettings:
    """Settings of the paper's RK4 Euler-angle integrator.

    Attributes
    ----------
    step_s : float
        RK4 step h, s, in (0, 10]; the paper: 0.1. Each sample interval is
        split into ceil(interval / step_s) equal steps.
    rates : {"hold", "linear"}
        Body rate inside a sample interval (erratum 6): ``"hold"`` holds the
        sample just read over the interval, as the paper's loop does;
        ``"linear"`` interpolates between the previous and the current
        sample (the first interval holds).
    initial : tuple of 3 float
        (psi, theta, phi) in rad one interval before the first sample; |theta| < pi/2.
    on_singular : {"raise", "hold"}
        When a step reaches |pitch| ~ 90 deg the integrator refuses the sample:
        ``"raise"`` raises :class:`SingularPitchError`; ``"hold"`` repeats the
        last good attitude for those samples and carries on.
    """

    step_s: float = 0.1
    rates: str = "hold"
    initial: tuple = (0.0, 0.0, 0.0)
    on_singular: str = "raise"

    def __post_init__(self):
        if not _is_real(self.step_s) or not 0.0 < self.step_s <= 10.0:
            raise ValueError(f"step_s must be a number in (0, 10] s, got {self.step_s!r}")
        if self.rates not in _RATES:
            raise ValueError(f"rates must be one of {', '.join(_RATES)}; got {self.rates!r}")
        if self.on_singular not in _ON_SINGULAR:
            raise ValueError(f"on_singular must be one of {', '.join(_ON_SINGULAR)}; got {self.on_singular!r}")
        try:
            initial = tuple(float(a) for a in self.initial)
        except (TypeError, ValueError):
            raise ValueError(f"initial must be (psi, theta, phi) in rad, got {self.initial!r}") from None
        if len(initial) != 3 or not all(math.isfinite(a) for a in initial) or abs(initial[1]) >= math.pi / 2:
            raise ValueError(f"initial must be 3 finite angles (psi, theta, phi) with |theta| < pi/2, got {self.initial!r}")
        object.__setattr__(self, "initial", initial)


# One source of truth for the defaults: the C core's.
_C_DEFAULTS = lib.qz_ahrs_default_settings()

# The ranges qz_ahrs_init accepts, checked here to name the culprit: (lowest, lowest allowed?, highest).
# Its rate-dependent limits (tau_acc_s >= 2 sample periods, rate_hz >= 1) are diagnosed from its refusal.
_AHRS_RANGES = {
    "tau_acc_s": (0.0, False, None), "tau_rate_ref_rad_s": (0.0, True, None), "bias_tau_rest_s": (0.0, False, None),
    "bias_tau_motion_s": (0.0, True, None), "bias_max_rad_s": (0.0, True, None),
    "rest_gyr_rad_s": (0.0, False, None), "rest_acc_mps2": (0.0, False, None),
    "rest_time_s": (0.0, True, None), "rest_filter_tau_s": (0.0, False, None),
    "acc_range_mps2": (0.0, False, None), "gyro_range_rad_s": (0.0, False, None),
    "gravity_mps2": (0.0, False, None), "latency_s": (0.0, True, 0.1),
}
_FLT_MAX = float(np.finfo(np.float32).max)


def _unit(name: str) -> str:
    for suffix, unit in (("_rad_s", "rad/s"), ("_mps2", "m/s^2"), ("_s", "s")):
        if name.endswith(suffix):
            return unit
    return ""


def _ahrs_setting(name: str, value) -> float:
    low, closed, high = _AHRS_RANGES[name]
    valid = f"{'[' if closed else '('}{low:g}, {'inf)' if high is None else f'{high:g}]'} {_unit(name)}"
    if not _is_real(value) or abs(value) > _FLT_MAX:
        raise ValueError(f"{name} must be a finite number in {valid}, got {value!r}")
    # The C core sees the float32 value, so the range is checked on it.
    v32 = float(np.float32(value))
    if (v32 < low if closed else v32 <= low) or (high is not None and v32 > float(np.float32(high))):
        raise ValueError(f"{name} must be in {valid}, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class QuetzalSettings:
    """Settings of Quetzal's estimator: ``QzAhrsSettings`` field by field, same names and units.

    The defaults are the C core's ``qz_ahrs_default_settings()``, the general tune (shown
    here as of writing); :meth:`flight` gives the vehicle's. docs/attitude.md explains each one.

    Attributes
    ----------
    tau_acc_s : float
        Time constant of the accelerometer low-pass in the quasi-inertial frame, s, > 0
        and at least two sample periods (default 6, flight 3): a 2nd-order Butterworth with cut-off
        sqrt(2) / (2 pi tau_acc_s) Hz. Longer rides out longer accelerations, shorter
        corrects gyro drift faster. With ``tau_rate_ref_rad_s`` it is the value without rotation.
    tau_rate_ref_rad_s : float
        Rotation-adaptive time constant, rad/s, >= 0 (default 0.1745 = 10 deg/s; flight 0: off):
        the low-pass uses tau_acc_s * (1 + W / tau_rate_ref_rad_s)^(-1/3), W the horizontal
        rotation rate low-passed over tau_acc_s. Fast tumbling shortens it, since the gyro's
        scale error then drifts the vertical faster. docs/attitude.md gives the argument and its evaluation on BROAD.
    bias_tau_rest_s : float
        Time constant of the bias estimate while at rest, s, > 0 (default 3).
    bias_tau_motion_s : float
        Time constant of the bias estimate in motion, s, >= 0; 0 turns it off (default 300).
    bias_max_rad_s : float
        Bias estimates are clamped to +-this, rad/s, >= 0 (default 0.0873 = 5 deg/s).
    rest_gyr_rad_s : float
        Rest: gyro deviation from its low-passed mean below this, rad/s, > 0 (default 0.0349 = 2 deg/s).
    rest_acc_mps2 : float
        Rest: accelerometer deviation from its low-passed mean below this, m/s^2, > 0 (default 0.5).
    rest_time_s : float
        Rest: both criteria must hold this long, s, >= 0 (default 1.5).
    rest_filter_tau_s : float
        Time constant of the rest detector's low-pass, s, > 0 (default 0.5).
    acc_range_mps2 : float
        An accelerometer axis at or beyond this is saturated and the sample is not used,
        m/s^2, > 0 (default 16 g). Samples merely far from g are kept: the low-pass in the
        quasi-inertial frame averages them out, and rejecting them one-sidedly biases it.
    gyro_range_rad_s : float
        |gyro| at or above this on any axis counts as saturated, rad/s, > 0 (default 34.9 = 2000 deg/s).
    gravity_mps2 : float
        Local gravity, m/s^2, > 0 (default 9.80665).
    latency_s : float
        The sensor's known delay, s, in [0, 0.1]: the output is predicted this far ahead
        along the gyro rate (default 0: no prediction). A calibration value, not a tuning knob.

    Raises
    ------
    ValueError
        One line naming the setting and its valid range, for a value out of range or not a number.
    """

    tau_acc_s: float = _C_DEFAULTS.tau_acc_s
    tau_rate_ref_rad_s: float = _C_DEFAULTS.tau_rate_ref_rad_s
    bias_tau_rest_s: float = _C_DEFAULTS.bias_tau_rest_s
    bias_tau_motion_s: float = _C_DEFAULTS.bias_tau_motion_s
    bias_max_rad_s: float = _C_DEFAULTS.bias_max_rad_s
    rest_gyr_rad_s: float = _C_DEFAULTS.rest_gyr_rad_s
    rest_acc_mps2: float = _C_DEFAULTS.rest_acc_mps2
    rest_time_s: float = _C_DEFAULTS.rest_time_s
    rest_filter_tau_s: float = _C_DEFAULTS.rest_filter_tau_s
    acc_range_mps2: float = _C_DEFAULTS.acc_range_mps2
    gyro_range_rad_s: float = _C_DEFAULTS.gyro_range_rad_s
    gravity_mps2: float = _C_DEFAULTS.gravity_mps2
    latency_s: float = _C_DEFAULTS.latency_s

    def __post_init__(self):
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, _ahrs_setting(f.name, getattr(self, f.name)))

    @classmethod
    def flight(cls) -> "QuetzalSettings":
        """The vehicle's tune, the C core's ``qz_ahrs_flight_settings()``: the general one with
        tau_acc_s 3 and the rotation-adaptive time constant off (``dataclasses.replace`` changes
        a field of it).

        A hovering vehicle hardly rotates, so the general tune's longer time constant would pass
        more gyro drift into its attitude; docs/attitude.md compares the two.
        """
        c = lib.qz_ahrs_flight_settings()
        return cls(**{f.name: getattr(c, f.name) for f in dataclasses.fields(cls)})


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


@dataclass(frozen=True)
class _Method:
    settings_type: type
    needs_acc: bool
    finite_gyr: bool  # the method refuses non-finite gyro samples (else they are the estimator's business)
    run: Callable  # (gyr (N,3) float32, acc (N,3) float32 or None, rate_hz, settings) -> (N,4) float64


def _is_real(x) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) and math.isfinite(x)


def _run_paper_c(gyr: np.ndarray, dt_s: float, s: PaperSettings, want_euler: bool):
    """One qz_batch_paper_attitude call; returns (q (N,4), euler (N,3) or None, refused count)."""
    c = ffi.new("QzPaperAttitudeSettings *")
    c.step_s, c.rates = s.step_s, _RATES[s.rates]
    # A uniformly sampled log has no time jumps to guard against: admit its interval.
    c.max_dt_s = max(lib.qz_paper_attitude_default_settings().max_dt_s, dt_s)
    if lib.qz_paper_attitude_check_settings(c) != lib.QZ_OK:
        raise ValueError(f"step_s = {s.step_s} s with samples every {dt_s:.6g} s is out of the "
                         "integrator's range (at most 10000 RK4 steps per sample, 3600 s between samples)")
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


_METHODS: dict[str, _Method] = {
    "paper": _Method(PaperSettings, needs_acc=False, finite_gyr=True, run=_paper),
    "quetzal": _Method(QuetzalSettings, needs_acc=True, finite_gyr=False, run=_quetzal),
}
DEFAULT_METHOD = "quetzal"


def methods() -> dict[str, type]:
    """The registered methods and their settings dataclasses (fields = accepted settings)."""
    return {name: m.settings_type for name, m in _METHODS.items()}


def _settings(method: str, settings: dict):
    if method not in _METHODS:
        raise ValueError(f"unknown attitude method {method!r}; valid methods: {', '.join(_METHODS)}")
    settings_type = _METHODS[method].settings_type
    valid = [f.name for f in dataclasses.fields(settings_type)]
    unknown = sorted(set(settings) - set(valid))
    if unknown:
        raise ValueError(f"unknown setting(s) {', '.join(unknown)} for method {method!r}; "
                         f"valid settings: {', '.join(valid)}")
    return settings_type(**settings)


def _log(gyr, acc, rate_hz, method: str):
    m = _METHODS[method]
    if not _is_real(rate_hz) or rate_hz <= 0:
        raise ValueError(f"rate_hz must be a positive finite number, got {rate_hz!r}")
    # Values past float32's range become inf, which the estimator flags as saturated.
    with np.errstate(over="ignore"):
        gyr32 = float32_rows(gyr, 3, "gyr")
    if np.ndim(gyr) != 2:
        raise ValueError(f"gyr must have shape (N, 3), got {np.shape(gyr)}")
    if m.finite_gyr and not np.isfinite(gyr32).all():
        bad = ~np.isfinite(gyr32).all(axis=1)
        raise ValueError(f"gyr has {int(bad.sum())} non-finite samples, first at sample {int(np.argmax(bad))}")
    acc32 = None
    if acc is not None:
        with np.errstate(over="ignore"):
            acc32 = float32_rows(acc, 3, "acc")
        if np.ndim(acc) != 2 or len(acc32) != len(gyr32):
            raise ValueError(f"acc must have shape ({len(gyr32)}, 3) like gyr, got {np.shape(acc)}")
    elif m.needs_acc:
        raise ValueError(f"method {method!r} needs the accelerometer: pass acc of shape (N, 3) in m/s^2 "
                         "(specific force), or method='paper' for the gyro-only integrator")
    return gyr32, acc32


def estimate(gyr, acc, rate_hz, method: str = DEFAULT_METHOD, **settings) -> np.ndarray:
    """Attitude over a whole IMU log.

    Parameters
    ----------
    gyr : array_like, shape (N, 3)
        Body rates, rad/s, body FRD axes, sampled uniformly at ``rate_hz``.
        (``"quetzal"``: NaN or saturated samples are flagged and skipped.)
    acc : array_like, shape (N, 3), or None
        Specific force, m/s^2, body axes, same samples: at rest it points up
        (+9.81 on an axis pointing up). Required by ``"quetzal"``; may be None for
        ``"paper"``, which does not use it.
    rate_hz : float
        Sample rate, Hz (``"quetzal"``: at least 1 Hz).
    method : str
        A registered method (see :func:`methods`); the default is ``"quetzal"``.
    **settings
        Fields of the method's settings dataclass (:class:`QuetzalSettings`,
        :class:`PaperSettings`).

    Returns
    -------
    numpy.ndarray, shape (N, 4)
        Body-to-NED quaternions [w, x, y, z], float64; row k is the attitude at sample k
        (``"quetzal"``: with an arbitrary heading offset).

    Raises
    ------
    ValueError
        For an unknown method or setting, a bad value, or a log of the wrong shape.
    SingularPitchError
        ``"paper"`` with ``on_singular="raise"``, when the integration reaches |pitch| ~ 90 deg.
    """
    s = _settings(method, settings)
    gyr32, acc32 = _log(gyr, acc, rate_hz, method)
    return _METHODS[method].run(gyr32, acc32, float(rate_hz), s)


def estimate_full(gyr, acc, rate_hz, **settings) -> AttitudeResult:
    """The default method's whole output: like ``estimate(gyr, acc, rate_hz, "quetzal", ...)``.

    Takes the same arguments (``acc`` required; settings: :class:`QuetzalSettings`)
    and makes the same single ``qz_batch_ahrs`` call.

    Returns
    -------
    AttitudeResult
        Quaternions, 3-2-1 angles, bias estimate, rest / convergence / rejection flags per sample.
    """
    s = _settings("quetzal", settings)
    gyr32, acc32 = _log(gyr, acc, rate_hz, "quetzal")
    q32, bias, flags = _run_quetzal(gyr32, acc32, float(rate_hz), s)
    q = q32.astype(np.float64)
    euler = quat_to_euler(q) if len(q) else np.empty((0, 3))
    return AttitudeResult(
        q=q, euler=euler, bias=bias.astype(np.float64),
        rest=(flags & _FLAG_REST) != 0, converged=(flags & _FLAG_CONVERGED) != 0,
        rejected_gyro=(flags & lib.QZ_AHRS_REJECT_GYRO) != 0, rejected_acc=(flags & lib.QZ_AHRS_REJECT_ACC) != 0,
        rate_hz=float(rate_hz), settings=s)


def paper_euler(gyr, rate_hz, **settings) -> np.ndarray:
    """The paper method's 3-2-1 angles: like ``estimate(gyr, None, rate_hz, "paper", ...)``.

    Returns
    -------
    numpy.ndarray, shape (N, 3)
        [psi, theta, phi] in rad at each sample, float64 (psi, phi wrapped to (-pi, pi]).
    """
    s = _settings("paper", settings)
    gyr32, _ = _log(gyr, None, rate_hz, "paper")
    return _paper(gyr32, None, float(rate_hz), s, want_euler=True)[1]
