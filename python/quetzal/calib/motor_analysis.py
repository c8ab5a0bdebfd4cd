"""One motor's characterisation from its bench rows (see :mod:`quetzal.calib.motors` for the
whole bench, the units and the thrust-curve form): start and saturation duty, the rpm fit, kF
and kM, the thrust curve, lift and hover, and the time constants of a timed log.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from quetzal.calib.motor_fits import (
    DUTY_DECIMALS,
    PolyFit,
    SquareLaw,
    ThrustCurve,
    detect_saturation,
    fit_poly,
    fit_square_law,
    fit_thrust_curve,
    levels,
    solve_poly,
    start_duty,
)
from quetzal.calib.motor_steps import StepFit, steady_from_log

GRAVITY = 9.80665            # m/s², standard gravity (as the simulator)
RPM_TO_RAD_S = 2.0 * math.pi / 60.0
PAPER_KV_RPM_PER_V = 1050.0  # Table 1


class MotorDataError(ValueError):
    """Bad bench data: reported as one line, exit code 2."""


@dataclass(frozen=True, eq=False)
class MotorSeries:
    """One motor's rows, in file order. Arrays are (N,); NaN marks a value not measured.

    ``t_s`` is None for steady points; for a timed step log it holds the sample times (s,
    strictly increasing) and ``duty_pct`` the commanded duty at each sample.
    """

    motor: int
    duty_pct: np.ndarray
    rpm: np.ndarray
    thrust_n: np.ndarray
    torque_nm: np.ndarray
    voltage_v: np.ndarray
    current_a: np.ndarray
    t_s: np.ndarray | None = None


@dataclass(frozen=True)
class Settings:
    """What the analysis needs beyond the data. ``kf_n_s2`` stands in for missing thrust."""

    mass_kg: float = 0.4                 # the airframe, for lift and hover (Table 1: 400 g)
    esc_min_duty_pct: float = 5.0        # the ESC's nominal stop pulse (1.0 ms at 50 Hz)
    esc_max_duty_pct: float = 10.0       # its nominal full throttle (2.0 ms at 50 Hz)
    spin_threshold_rpm: float = 100.0    # above this a motor counts as spinning
    kf_n_s2: float | None = None         # N/(rad/s)², when the bench has no thrust column
    rpm_fit: str = "auto"                # "auto" (F-test), "linear" or "quadratic"
    kv_rpm_per_v: float = PAPER_KV_RPM_PER_V
    plateau_slope_ratio: float = 0.15    # a plateau rises at most this fraction of the rising slope
    max_duty_margin: float = 0.1         # flag a usable top below max − margin·(max − min)


@dataclass(frozen=True)
class MotorResult:
    """Everything found for one motor; None where the data do not allow it (see ``notes``)."""

    motor: int
    points: int
    levels: int
    duty_tested_pct: tuple[float, float]
    start_duty_pct: float | None
    saturation_duty_pct: float | None
    saturation_rpm: float | None
    max_usable_duty_pct: float | None
    rpm_fit: PolyFit | None
    kf: SquareLaw | None          # N/(rad/s)²
    km: SquareLaw | None          # N·m/(rad/s)²
    thrust_source: str | None     # "measured", "kF" (given) or None
    thrust_fit: PolyFit | None    # thrust = c0 + c1·d + c2·d², N, on the usable range
    thrust_curve: ThrustCurve | None
    lift_duty_pct: float | None   # lowest tested duty with 4·thrust ≥ m·g
    hover_duty_pct: float | None  # where thrust_fit gives m·g/4
    hover_throttle: float | None  # u at hover
    hover_rpm: float | None
    hover_current_a: float | None
    hover_power_w: float | None
    tau_up_s: float | None
    tau_down_s: float | None
    log_period_s: float | None
    steps: tuple[StepFit, ...]
    max_duty_flag: bool
    notes: tuple[str, ...]
    # (duty %, mean rpm) per level: what the plot and the text report show.
    level_duty_pct: tuple[float, ...] = field(default=(), repr=False)
    level_rpm: tuple[float, ...] = field(default=(), repr=False)
    level_thrust_n: tuple[float, ...] = field(default=(), repr=False)  # NaN where not measured


def _median_tau(steps: tuple[StepFit, ...], direction: str) -> float | None:
    """Median time constant of the resolved steps one way; start-ups from rest only if nothing else."""
    mine = [s for s in steps if s.direction == direction and math.isfinite(s.tau_se_s)]
    running = [s for s in mine if not s.from_rest]
    use = running or mine
    return float(np.median([s.tau_s for s in use])) if use else None


def analyse_motor(series: MotorSeries, st: Settings) -> tuple[MotorResult, list[str]]:
    """One motor's characterisation and the warnings it raises (also kept in its notes).

    Parameters
    ----------
    series : MotorSeries
        One motor's bench data: duty (%), rpm, and optionally time (s), thrust (N), torque (N m),
        voltage (V) and current (A), each shape (N,).
    st : Settings
        The analysis settings (spin threshold in rpm, fit modes, ESC duty range in %, mass in kg, ...).

    Returns
    -------
    tuple of (MotorResult, list of str)
        The motor's start and saturation duty (%), fits, hover point, time constants (s) and notes;
        and the warnings among those notes.

    Raises
    ------
    MotorDataError
        When a step log has no held duty.
    """
    notes, warnings = [], []
    thr = st.spin_threshold_rpm
    extra = (series.thrust_n, series.torque_nm, series.voltage_v, series.current_a)
    steps, period = (), None
    if series.t_s is not None:
        period = float(np.median(np.diff(series.t_s))) if len(series.t_s) > 1 else None
        duty, rpm, extra, steps = steady_from_log(series.t_s, series.duty_pct, series.rpm, thr, extra)
        if not len(duty):
            raise MotorDataError(f"motor {series.motor}: no duty held for 3 samples or more: a step log needs "
                                 "holds between its steps (is this a ramp?)")
        if not steps:
            notes.append("no duty step with a measurable rpm change: no time constants")
    else:
        duty, rpm = series.duty_pct, series.rpm
    thrust, torque, volts, amps = extra
    d_lv, r_lv, i_lv, v_lv = levels(duty, rpm, amps, volts)
    start, note = start_duty(d_lv, r_lv, thr)
    if note:
        notes.append(note)
    spin_lv = r_lv > thr
    sat = detect_saturation(d_lv[spin_lv], r_lv[spin_lv], st.plateau_slope_ratio) if start is not None else None
    full = sat[0] if sat else (float(d_lv[spin_lv].max()) if spin_lv.any() else None)
    spinning = rpm > thr
    usable = spinning & (duty <= (full if full is not None else -1.0) + 1e-9)
    omega = rpm * RPM_TO_RAD_S

    rpm_fit = None
    if len(np.unique(np.round(duty[usable], DUTY_DECIMALS))) >= 2:
        rpm_fit = fit_poly(duty[usable], rpm[usable], st.rpm_fit)
    elif start is not None:
        notes.append("fewer than 2 spinning duty levels below saturation: no rpm fit")

    def square_law(y, what):
        ok = spinning & np.isfinite(y)
        if ok.sum() >= 2:
            return fit_square_law(omega[ok], np.abs(y[ok]))
        if np.isfinite(y).any():
            notes.append(f"fewer than 2 spinning points with {what}: no fit")
        return None

    kf, km = square_law(thrust, "thrust"), square_law(torque, "torque")
    source, force = None, None
    if np.isfinite(thrust).any():
        source, force = "measured", thrust
    elif st.kf_n_s2 is not None:
        source, force = "kF", st.kf_n_s2 * omega**2

    thrust_fit = curve = lift = hover = hover_u = hover_rpm = hover_i = hover_p = None
    weight_per_rotor = st.mass_kg * GRAVITY / 4.0
    if force is not None:
        ok = usable & np.isfinite(force)
        if len(np.unique(np.round(duty[ok], DUTY_DECIMALS))) >= 3:
            thrust_fit = fit_poly(duty[ok], force[ok], "quadratic")
            curve = fit_thrust_curve(duty[ok], force[ok], start, full, st.esc_min_duty_pct, st.esc_max_duty_pct)
            if curve is None:
                notes.append("thrust does not rise with duty: no thrust-curve factor")
            elif not 0.0 <= curve.factor <= 1.0:
                notes.append(f"thrust-curve factor {curve.factor:.3g} is outside PX4's [0, 1] (ArduPilot: [-1, 1]): "
                             "the form needs thrust near zero at the start duty; THR_MDL_FAC / MOT_THST_EXPO are "
                             "clipped")
        else:
            notes.append("fewer than 3 usable duty levels with thrust: no thrust curve, no hover duty")
        f_lv = levels(duty, force)[1]
        lifts = np.flatnonzero(f_lv >= weight_per_rotor)  # 4·F >= m·g
        lift = float(d_lv[lifts[0]]) if lifts.size else None
        if thrust_fit is not None:
            hover = solve_poly(thrust_fit, weight_per_rotor, start, full)
            if hover is None:
                notes.append(f"cannot hover {st.mass_kg:g} kg between {start:.2f} and {full:.2f} %: the thrust fit "
                             f"stays below m*g/4 = {weight_per_rotor:.3g} N there")
            else:
                hover_u = (hover - start) / (full - start)
                hover_rpm = float(rpm_fit(hover)) if rpm_fit else None
                hover_i = _interp(hover, d_lv, i_lv)
                hover_p = _interp(hover, d_lv, v_lv * i_lv)
    elif start is not None:
        notes.append("no thrust column and no --kf: no lift or hover duty, no thrust curve")

    tau_up, tau_down = _median_tau(steps, "up"), _median_tau(steps, "down")
    for name, tau in (("spin-up", tau_up), ("spin-down", tau_down)):
        if tau is not None and period is not None and period > tau / 3.0:
            warnings.append(f"motor {series.motor}: the log period {period * 1e3:.3g} ms is not well below the "
                            f"{name} time constant {tau * 1e3:.3g} ms (more than tau/3): log at "
                            f"{3.0 / tau:.0f} Hz or faster to resolve it")
    if steps and tau_up is None and tau_down is None:
        warnings.append(f"motor {series.motor}: no step resolves a time constant: it is below the log period "
                        f"{period * 1e3:.3g} ms")

    margin_top = st.esc_max_duty_pct - st.max_duty_margin * (st.esc_max_duty_pct - st.esc_min_duty_pct)
    flagged = bool(sat is not None and sat[0] < margin_top)
    if sat is None and full is not None and full < margin_top:
        notes.append(f"tested only up to {full:g} % without reaching a plateau: saturation not determined")
    notes.extend(warnings)
    result = MotorResult(
        series.motor, len(series.duty_pct), len(d_lv), (float(d_lv[0]), float(d_lv[-1])), start,
        sat[0] if sat else None, sat[1] if sat else None, full, rpm_fit, kf, km, source, thrust_fit, curve,
        lift, hover, hover_u, hover_rpm, hover_i, hover_p, tau_up, tau_down, period, tuple(steps), flagged,
        tuple(notes),
        tuple(float(x) for x in d_lv), tuple(float(x) for x in r_lv),
        tuple(float(x) for x in (levels(duty, force)[1] if force is not None else np.full(len(d_lv), np.nan))))
    return result, warnings


def _interp(x: float, xs: np.ndarray, ys: np.ndarray) -> float | None:
    ok = np.isfinite(ys)
    return float(np.interp(x, xs[ok], ys[ok])) if ok.sum() >= 2 else None
