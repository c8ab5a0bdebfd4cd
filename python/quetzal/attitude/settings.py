"""The methods' settings dataclasses and their range checks.

Each field name is a keyword setting :func:`quetzal.attitude.estimate` accepts; a bad value is
refused here with one line naming the setting and its valid range.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from quetzal.core import lib

_RATES = {"hold": lib.QZ_RK4_HOLD, "linear": lib.QZ_RK4_LINEAR}
_ON_SINGULAR = ("raise", "hold")


def _is_real(x) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) and math.isfinite(x)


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
            raise ValueError("initial must be 3 finite angles (psi, theta, phi) with |theta| < pi/2, "
                             f"got {self.initial!r}")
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

        Returns
        -------
        QuetzalSettings
            Every field as the compiled core's ``qz_ahrs_flight_settings()`` sets it (float32 values).
        """
        c = lib.qz_ahrs_flight_settings()
        return cls(**{f.name: getattr(c, f.name) for f in dataclasses.fields(cls)})
