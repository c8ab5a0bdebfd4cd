"""Motor and ESC characterisation from bench data (``quetzal calibrate motors``).

Pure functions over numpy arrays returning frozen dataclasses; reading the CSV and drawing the
figure live in :mod:`quetzal.calib.motors_io`, the fitting primitives in
:mod:`quetzal.calib.motor_fits` (step responses in :mod:`quetzal.calib.motor_steps`), one motor's
analysis in :mod:`quetzal.calib.motor_analysis`. Units: duty in % of the PWM period, rotor speed in
rpm where a name says so and rad/s in kF and kM, thrust N, torque N·m, time s.

The thrust curve is the form PX4 (``THR_MDL_FAC``) and ArduPilot (``MOT_THST_EXPO``) both use,
``T/T_max = (1 − f)·u + f·u²`` with ``u`` the command normalised over the usable range: u = 0
at the start duty (where PWM_MIN / MOT_SPIN_MIN belong) and u = 1 at the maximum usable duty
(the saturation duty, or the highest duty tested). The lift and hover duties come from a free
quadratic of thrust against duty instead, which also fits a motor's idle thrust.
See docs/calibration.md, "Motors and ESCs".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quetzal.calib.motor_analysis import (  # noqa: F401
    GRAVITY,
    PAPER_KV_RPM_PER_V,
    RPM_TO_RAD_S,
    MotorDataError,
    MotorResult,
    MotorSeries,
    Settings,
    analyse_motor,
)
from quetzal.calib.motor_fits import PolyFit, SquareLaw, ThrustCurve
from quetzal.calib.motor_steps import StepFit

__all__ = ["MotorSeries", "Settings", "MotorResult", "MotorsReport", "Spread", "Table2Derived", "PolyFit",
           "SquareLaw", "StepFit", "ThrustCurve", "MotorDataError", "analyse", "analyse_motor", "derive_table2",
           "paper_table2", "vrms_speed", "spread"]

FORMAT_VERSION = 1


@dataclass(frozen=True)
class Spread:
    """Max − min of one quantity over the motors, also as % of their mean."""

    quantity: str
    unit: str
    minimum: float
    maximum: float
    spread: float
    spread_pct: float
    motor_min: int
    motor_max: int


@dataclass(frozen=True)
class Table2Derived:
    """Table 2's derived columns from its Vrms column: rpm = Kv·Vrms (erratum 4), deg/s = 6·rpm."""

    motor: int
    duty_pct: float
    vrms_v: float
    rpm: float
    deg_s: float
    rad_s: float


@dataclass(frozen=True)
class MotorsReport:
    format_version: int
    settings: Settings
    timed: bool
    motors: tuple[MotorResult, ...]
    spread: tuple[Spread, ...]
    derived: tuple[Table2Derived, ...]
    warnings: tuple[str, ...]
    flags: tuple[str, ...]


# ---------------------------------------------------------------------------------------------
# Table 2


def vrms_speed(vrms_v, kv_rpm_per_v: float = PAPER_KV_RPM_PER_V):
    """``(rpm, deg/s, rad/s)`` of ω = Kv·V; a revolution per minute is 360/60 = 6 deg/s.

    Parameters
    ----------
    vrms_v : array_like
        Motor RMS voltage, V.
    kv_rpm_per_v : float, optional
        The motor's Kv, rpm/V.

    Returns
    -------
    tuple of numpy.ndarray
        Rotor speed in rpm, deg/s and rad/s, each of the shape of ``vrms_v``.
    """
    rpm = kv_rpm_per_v * np.asarray(vrms_v, dtype=float)
    return rpm, 6.0 * rpm, rpm * RPM_TO_RAD_S


def derive_table2(rows, kv_rpm_per_v: float = PAPER_KV_RPM_PER_V) -> tuple[Table2Derived, ...]:
    """``rows`` of (motor, duty %, Vrms V) -> Table 2's derived columns.

    Parameters
    ----------
    rows : iterable of (int, float, float)
        (motor, duty in %, Vrms in V).
    kv_rpm_per_v : float, optional
        The motors' Kv, rpm/V.

    Returns
    -------
    tuple of Table2Derived
        Per row: motor, duty (%), Vrms (V), speed in rpm, deg/s and rad/s.
    """
    out = []
    for motor, duty, vrms in rows:
        rpm, deg_s, rad_s = vrms_speed(vrms, kv_rpm_per_v)
        out.append(Table2Derived(int(motor), float(duty), float(vrms), float(rpm), float(deg_s), float(rad_s)))
    return tuple(out)


def paper_table2(kv_rpm_per_v: float = PAPER_KV_RPM_PER_V) -> tuple[Table2Derived, ...]:
    """The paper's Table 2 (as :mod:`quetzal.paper` holds it) through :func:`derive_table2`.

    Parameters
    ----------
    kv_rpm_per_v : float, optional
        The motors' Kv, rpm/V.

    Returns
    -------
    tuple of Table2Derived
        Table 2's rows with their speeds (rpm, deg/s, rad/s).
    """
    from quetzal.paper import TABLE2_PRINTED  # imports the compiled core: only when asked

    return derive_table2([(m, float(pwm), float(mv) / 1000.0) for _, m, pwm, mv, _, _ in TABLE2_PRINTED],
                         kv_rpm_per_v)


_SPREAD = (("start_duty_pct", "%"), ("lift_duty_pct", "%"), ("hover_duty_pct", "%"),
           ("saturation_duty_pct", "%"), ("saturation_rpm", "rpm"), ("hover_rpm", "rpm"),
           ("kf", "N/(rad/s)^2"), ("km", "N*m/(rad/s)^2"), ("thrust_curve_factor", "1"),
           ("tau_up_s", "s"), ("tau_down_s", "s"))


def _quantity(m: MotorResult, name: str):
    if name in ("kf", "km"):
        fit = getattr(m, name)
        return fit.k if fit else None
    if name == "thrust_curve_factor":
        return m.thrust_curve.factor if m.thrust_curve else None
    return getattr(m, name)


def spread(motors: tuple[MotorResult, ...]) -> tuple[Spread, ...]:
    """Max − min (and as % of the mean) of each quantity that at least two motors have.

    Parameters
    ----------
    motors : tuple of MotorResult
        The motors' results.

    Returns
    -------
    tuple of Spread
        Per quantity: name, unit, lowest and highest value, their difference (in that unit) and as %
        of the mean, and which motors.
    """
    out = []
    for name, unit in _SPREAD:
        have = [(m.motor, _quantity(m, name)) for m in motors if _quantity(m, name) is not None]
        if len(have) < 2:
            continue
        ids, vals = zip(*have)
        lo, hi = int(np.argmin(vals)), int(np.argmax(vals))
        mean = float(np.mean(np.abs(vals)))
        out.append(Spread(name, unit, float(vals[lo]), float(vals[hi]), float(vals[hi] - vals[lo]),
                          float(100.0 * (vals[hi] - vals[lo]) / mean) if mean > 0 else math.nan, ids[lo], ids[hi]))
    return tuple(out)


def analyse(series: list[MotorSeries], st: Settings, derived: tuple[Table2Derived, ...] = ()) -> MotorsReport:
    """The whole bench: every motor, their spread, warnings and the max-duty flags.

    Parameters
    ----------
    series : list of MotorSeries
        Bench data, one series per motor.
    st : Settings
        Analysis settings.
    derived : tuple of Table2Derived, optional
        Table 2-style rows from a Vrms column, kept in the report.

    Returns
    -------
    MotorsReport
        Every motor's result, the spread between motors, warnings and max-duty flags.

    Raises
    ------
    MotorDataError
        With no data, when no motor spins, or as :func:`analyse_motor` raises it.
    """
    if not series:
        raise MotorDataError("no motor data")
    results, warnings = [], []
    for s in sorted(series, key=lambda s: s.motor):
        r, w = analyse_motor(s, st)
        results.append(r)
        warnings.extend(w)
    if all(r.start_duty_pct is None for r in results):
        raise MotorDataError(f"no motor spins: rpm never exceeds {st.spin_threshold_rpm:g} (--spin-rpm) at any "
                             "duty")
    flags = tuple(f"motor {r.motor} stops gaining speed at {r.saturation_duty_pct:.2f} % duty, well below the ESC's "
                  f"nominal {st.esc_max_duty_pct:g} % maximum: calibrate the ESC's throttle range (erratum 5)"
                  for r in results if r.max_duty_flag)
    return MotorsReport(FORMAT_VERSION, st, series[0].t_s is not None, tuple(results), spread(tuple(results)),
                        tuple(derived), tuple(warnings), flags)
