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
from dataclasses import dataclass
from typing import Callable

import numpy as np

from quetzal.attitude.runners import _FLAG_CONVERGED, _FLAG_REST, AttitudeResult, _paper, _quetzal, _run_quetzal

# _C_DEFAULTS stays reachable here, where it was before the split.
from quetzal.attitude.settings import _C_DEFAULTS, PaperSettings, QuetzalSettings, _is_real  # noqa: F401
from quetzal.core import float32_rows, lib
from quetzal.kinematics import SingularPitchError, quat_to_euler

__all__ = ["estimate", "estimate_full", "paper_euler", "methods", "QuetzalSettings", "AttitudeResult",
           "PaperSettings", "SingularPitchError", "DEFAULT_METHOD"]

# The public classes keep the public module as their home (repr, pickle, help) wherever they are defined.
for _cls in (PaperSettings, QuetzalSettings, AttitudeResult):
    _cls.__module__ = __name__
del _cls


@dataclass(frozen=True)
class _Method:
    settings_type: type
    needs_acc: bool
    finite_gyr: bool  # the method refuses non-finite gyro samples (else they are the estimator's business)
    run: Callable  # (gyr (N,3) float32, acc (N,3) float32 or None, rate_hz, settings) -> (N,4) float64


_METHODS: dict[str, _Method] = {
    "paper": _Method(PaperSettings, needs_acc=False, finite_gyr=True, run=_paper),
    "quetzal": _Method(QuetzalSettings, needs_acc=True, finite_gyr=False, run=_quetzal),
}
DEFAULT_METHOD = "quetzal"


def methods() -> dict[str, type]:
    """The registered methods and their settings dataclasses.

    Returns
    -------
    dict of str to type
        {method name: its settings dataclass}; the dataclass's fields are the settings
        :func:`estimate` accepts for that method.
    """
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

    Parameters
    ----------
    gyr : array_like, shape (N, 3)
        Body rates, rad/s, body FRD axes, sampled uniformly at ``rate_hz``; NaN or saturated
        samples are flagged and skipped.
    acc : array_like, shape (N, 3)
        Specific force, m/s^2, body axes, same samples (at rest it points up).
    rate_hz : float
        Sample rate, Hz, at least 1.
    **settings
        Fields of :class:`QuetzalSettings`.

    Returns
    -------
    AttitudeResult
        Quaternions, 3-2-1 angles, bias estimate, rest / convergence / rejection flags per sample.

    Raises
    ------
    ValueError
        For an unknown setting, a bad value, a missing ``acc`` or a log of the wrong shape.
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

    Parameters
    ----------
    gyr : array_like, shape (N, 3)
        Body rates, rad/s, body FRD axes, sampled uniformly at ``rate_hz``; all finite.
    rate_hz : float
        Sample rate, Hz.
    **settings
        Fields of :class:`PaperSettings` (initial angles, rate interpolation, ``on_singular``).

    Returns
    -------
    numpy.ndarray, shape (N, 3)
        [psi, theta, phi] in rad at each sample, float64 (psi, phi wrapped to (-pi, pi]).

    Raises
    ------
    ValueError
        For an unknown setting, a bad value, or a log of the wrong shape or with non-finite samples.
    SingularPitchError
        With ``on_singular="raise"``, when the integration reaches |pitch| ~ 90 deg.
    """
    s = _settings("paper", settings)
    gyr32, _ = _log(gyr, None, rate_hz, "paper")
    return _paper(gyr32, None, float(rate_hz), s, want_euler=True)[1]
