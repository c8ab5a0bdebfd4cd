"""Motor and ESC characterisation against analytic bench models and Table 2: kF, kM, the thrust curve,
start and saturation duty, the rpm fit and the max-duty flag."""

import math

import numpy as np
import pytest
from calib_motors_helpers import KF, KM, RPM, TABLE2_MIN, omega_ss, series, table2_like
from scipy.optimize import brentq

from quetzal.calib import motor_fits, motors

# ---------------------------------------------------------------------------------------------
# Table 2


def test_table2_derived_columns_match_the_printed_values():
    from quetzal.paper import TABLE2_PRINTED

    rows = motors.paper_table2()
    assert len(rows) == len(TABLE2_PRINTED) == 8
    for row, (_, motor, pwm, mv, rpm_txt, degs_txt) in zip(rows, TABLE2_PRINTED):
        assert (row.motor, row.duty_pct, row.vrms_v) == (motor, float(pwm), float(mv) / 1000.0)
        # Half a unit of the last printed digit: 792.75 prints as 792.8, 943.95 as 944.
        rpm_dec = len(rpm_txt.split(".")[1]) if "." in rpm_txt else 0
        assert abs(row.rpm - float(rpm_txt)) <= 0.5 * 10.0**-rpm_dec + 1e-9
        assert abs(row.deg_s - float(degs_txt)) <= 0.5 + 1e-9
        assert row.rad_s == pytest.approx(row.rpm * 2 * math.pi / 60)


# ---------------------------------------------------------------------------------------------
# Steady points


def test_kf_and_km_come_back_within_their_standard_errors(rng):
    duty = np.round(np.arange(5.3, 7.6, 0.05), 3)
    w = omega_ss(duty, 5.2)
    sigma_f, sigma_q = 0.02, 3e-4
    thrust = KF * w**2 + rng.normal(0.0, sigma_f, w.size)
    torque = KM * w**2 + rng.normal(0.0, sigma_q, w.size)
    r = motors.analyse([series(1, duty, w * RPM, thrust, torque)], motors.Settings()).motors[0]
    assert abs(r.kf.k - KF) < 3.0 * r.kf.se and abs(r.km.k - KM) < 3.0 * r.km.se  # one draw: 3 sigma
    # The standard error is the textbook one for a line through the origin in w^2.
    spinning = w * RPM > 100.0
    assert r.kf.se == pytest.approx(sigma_f / math.sqrt(np.sum(w[spinning] ** 4)), rel=0.25)
    assert r.km.se == pytest.approx(sigma_q / math.sqrt(np.sum(w[spinning] ** 4)), rel=0.25)


def test_kf_standard_error_covers_the_truth_about_68_percent_of_the_time(rng):
    w = np.linspace(100.0, 900.0, 25)
    inside = 0
    for _ in range(400):
        fit = motor_fits.fit_square_law(w, KF * w**2 + rng.normal(0.0, 0.03, w.size))
        inside += abs(fit.k - KF) < fit.se
    assert 0.62 < inside / 400 < 0.74


@pytest.mark.parametrize("factor", [0.2, 0.5, 0.8])
def test_thrust_curve_factor_comes_back_from_data_made_with_it(rng, factor):
    zero, full, tmax = 5.3, 7.6, 4.9
    duty = np.round(np.arange(5.0, 7.601, 0.05), 3)
    u = np.clip((duty - zero) / (full - zero), 0.0, None)
    thrust = tmax * ((1 - factor) * u + factor * u * u)
    rpm = np.sqrt(thrust / KF) * RPM
    noisy = np.where(rpm > 0, thrust + rng.normal(0.0, 0.01, duty.size), 0.0)
    # A low spin threshold puts u = 0 where the data's thrust starts (the 100 rpm default would
    # shift it by 0.05 % * 100 / 600 rpm, and f by about as much as its standard error).
    r = motors.analyse([series(1, duty, rpm, noisy)], motors.Settings(spin_threshold_rpm=1.0)).motors[0]
    c = r.thrust_curve
    assert c.se < 0.05
    assert abs(c.factor - factor) < 3.0 * c.se
    assert c.thr_mdl_fac == pytest.approx(c.factor) and c.mot_thst_expo == pytest.approx(c.factor)
    assert c.zero_duty_pct == pytest.approx(zero, abs=0.03) and c.full_duty_pct == pytest.approx(full)
    assert c.mot_spin_max == pytest.approx((full - 5.0) / 5.0)
    # Hover where the true curve gives m g / 4, found independently by bisection.
    truth = brentq(lambda d: tmax * ((1 - factor) * (d - zero) / (full - zero) + factor * ((d - zero) / (full - zero))
                                     ** 2) - 0.4 * 9.80665 / 4, zero, full)
    assert r.hover_duty_pct == pytest.approx(truth, abs=0.01)
    assert r.lift_duty_pct == pytest.approx(duty[np.argmax(thrust >= 0.4 * 9.80665 / 4)])


def test_start_duty_interpolates_where_rpm_crosses_the_threshold():
    duty, rpm = [5.0, 5.2, 5.4, 5.6], [0.0, 0.0, 500.0, 900.0]
    r = motors.analyse([series(1, duty, rpm)], motors.Settings(spin_threshold_rpm=100.0)).motors[0]
    assert r.start_duty_pct == pytest.approx(5.2 + 0.2 * 100.0 / 500.0)


def test_rpm_fit_is_linear_for_a_line_and_matches_scipy():
    from scipy.stats import linregress

    duty = np.linspace(5.5, 7.5, 15)
    rpm = 1000.0 + 2500.0 * (duty - 5.5) + np.random.default_rng(3).normal(0.0, 5.0, duty.size)
    fit = motors.analyse([series(1, duty, rpm)], motors.Settings()).motors[0].rpm_fit
    ref = linregress(duty, rpm)
    assert len(fit.coeffs) == 2
    assert fit.coeffs == pytest.approx((ref.intercept, ref.slope), rel=1e-9)
    assert fit.r2 == pytest.approx(ref.rvalue**2, rel=1e-9)


def test_table2_like_sweep_finds_the_plateau_and_flags_the_low_maximum(rng):
    report = motors.analyse(table2_like(rng=rng), motors.Settings())
    for m in report.motors:
        assert m.saturation_duty_pct == pytest.approx(7.6, abs=0.02)
        assert m.max_duty_flag and m.max_usable_duty_pct == m.saturation_duty_pct
        # Spinning starts between the last still level and Table 2's minimum.
        assert TABLE2_MIN[m.motor][0] - 0.2 < m.start_duty_pct <= TABLE2_MIN[m.motor][0]
    assert len(report.flags) == 4 and all("erratum 5" in f for f in report.flags)
    for flag, m in zip(report.flags, report.motors):
        assert f"motor {m.motor} stops gaining speed at {m.saturation_duty_pct:.2f} % duty" in flag
    spread = {s.quantity: s for s in report.spread}
    starts = [m.start_duty_pct for m in report.motors]
    assert spread["start_duty_pct"].spread == pytest.approx(max(starts) - min(starts))
    assert spread["start_duty_pct"].spread == pytest.approx(0.6, abs=0.01)
    assert spread["start_duty_pct"].spread_pct == pytest.approx(100 * 0.6 / np.mean(starts), abs=0.2)
    assert spread["saturation_duty_pct"].spread < 0.04


def test_an_esc_that_reaches_its_nominal_top_is_not_flagged():
    report = motors.analyse(table2_like(esc_full=9.8), motors.Settings())
    assert report.flags == () and not any(m.max_duty_flag for m in report.motors)
    assert all(m.saturation_duty_pct == pytest.approx(9.8, abs=0.02) for m in report.motors)


def test_a_concave_curve_without_saturation_has_no_plateau():
    duty = np.round(np.arange(5.4, 10.001, 0.2), 3)
    rpm = 9000.0 * np.sqrt((duty - 5.2) / 4.8)  # slope halves across the range, never flat
    r = motors.analyse([series(1, duty, rpm)], motors.Settings()).motors[0]
    assert r.saturation_duty_pct is None and not r.max_duty_flag
    assert r.max_usable_duty_pct == pytest.approx(10.0)
