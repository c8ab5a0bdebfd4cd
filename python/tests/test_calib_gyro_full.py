"""Gyro calibration, the full model: scale, cross-axis, bias, g-sensitivity and temperature terms
recovered from synthetic runs with known (seeded) parameters, within their standard errors."""

import math

import numpy as np
import pytest
from calib_gyro_helpers import AXES, B_TRUE, COUNTS_PER_DPS, FULL_RATES, S_TRUE, ZERO_COUNTS, full_records, table_record

from quetzal.calib import GyroCalibrationError, GyroRecord, apply_calibration, calibrate


def test_full_model_recovers_known_scale_cross_axis_and_bias_within_its_standard_errors(rng):
    cal = calibrate(full_records(rng), "full")
    assert np.all(np.abs(cal.sensitivity - S_TRUE) < 4 * cal.sensitivity_se)
    assert np.all(np.abs(cal.bias - B_TRUE) < 4 * cal.bias_se)
    truth = np.linalg.inv(S_TRUE) * math.pi / 180
    assert np.all(np.abs(cal.matrix - truth) < 4 * cal.matrix_se)
    assert cal.residual_rms_dps < 0.1
    assert cal.residual_rms_ppm_fs == pytest.approx(1e6 * cal.residual_rms_dps / 40, rel=1e-4)


def test_full_model_standard_errors_cover_the_truth_at_the_normal_rate():
    # Over many seeds, (estimate - truth) / SE must look like N(0, 1): rms near 1 (not just "small").
    z_s, z_b, z_m = [], [], []
    truth_m = np.linalg.inv(S_TRUE) * math.pi / 180
    for seed in range(40):
        cal = calibrate(full_records(np.random.default_rng(seed), noise=1.0), "full")
        z_s.append((cal.sensitivity - S_TRUE) / cal.sensitivity_se)
        z_b.append((cal.bias - B_TRUE) / cal.bias_se)
        z_m.append((cal.matrix - truth_m) / cal.matrix_se)
    for z in (z_s, z_b, z_m):
        assert 0.85 < np.sqrt(np.mean(np.square(z))) < 1.15


def test_corrected_readings_reproduce_the_reference(rng):
    recs = full_records(rng, noise=0.0)
    cal = calibrate(recs, "full")
    for rec in recs:
        assert np.degrees(apply_calibration(cal, rec.raw)) == pytest.approx(rec.ref_dps, abs=1e-8)


def test_plateaus_at_an_adc_rail_are_left_out(rng):
    # Counts of a 10-bit ADC with 0.62 counts per deg/s about 418: +-40 deg/s stays inside, 1200 does not.
    rec = table_record(rng, (0, 20, -20, 40, 1200, 0), "x", COUNTS_PER_DPS * np.eye(3), ZERO_COUNTS * np.ones(3))
    clipped = GyroRecord(rec.t, rec.ref_dps, np.clip(rec.raw, 0, 1023), "counts", rails=(0, 1023))
    cal = calibrate(clipped, "paper")
    assert [p.saturated for p in cal.plateaus] == [False] * 4 + [True, False]
    assert not cal.used[4] and any("touch an ADC rail" in n for n in cal.notes)
    assert abs(cal.lines[0].m - COUNTS_PER_DPS) < 4 * cal.lines[0].m_se


def test_a_dead_axis_is_named_rather_than_inverted(rng):
    s_dead = S_TRUE.copy()
    s_dead[1] = 0.0  # the y reading holds its bias whatever the rate
    with pytest.raises(GyroCalibrationError, match="the y reading does not follow the rate"):
        calibrate(full_records(rng, s=s_dead), "full")
    with pytest.raises(GyroCalibrationError, match="the y reading does not follow the rate"):
        calibrate(full_records(rng, s=s_dead), "paper")


def orientation_records(rng, g_true, orientations):
    recs = []
    for k, up in enumerate(orientations):
        f = 9.80665 * np.asarray(up, float)
        for a in AXES:
            recs.append(table_record(rng, FULL_RATES, a, S_TRUE, B_TRUE, noise=0.3, force=(f, g_true),
                                     t0=1000.0 * k + 100.0 * AXES.index(a), source=f"{up}-{a}"))
    return recs


def test_g_sensitivity_is_recovered_from_six_orientations(rng):
    g_true = np.array([[0.02, -0.01, 0.005], [0.0, 0.015, -0.01], [0.01, 0.0, -0.02]])
    six = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    cal = calibrate(orientation_records(rng, g_true, six), "full")
    assert cal.g_sensitivity is not None
    assert np.all(np.abs(cal.g_sensitivity - g_true) < 4 * cal.g_sensitivity_se)
    assert np.all(np.abs(cal.bias - B_TRUE) < 4 * cal.bias_se)


def test_g_sensitivity_is_skipped_with_a_reason_for_one_orientation(rng):
    recs = orientation_records(rng, np.zeros((3, 3)), [(0, 0, -1)])
    cal = calibrate(recs, "full")
    assert cal.g_sensitivity is None
    assert any("g-sensitivity not fitted" in n and "1 orientation" in n for n in cal.notes)
    with pytest.raises(GyroCalibrationError, match="cannot fit the g-sensitivity"):
        calibrate(recs, "full", g_sensitivity="on")


@pytest.mark.parametrize("coeffs, degree", [([[0.03], [-0.02], [0.04]], 1),
                                            ([[0.03, 0.002], [-0.02, 0.001], [0.04, -0.003]], 2)])
def test_temperature_polynomial_degree_is_chosen_and_its_coefficients_recovered(rng, coeffs, degree):
    # Each run warms by 10 C; the rest plateaus at its ends see different temperatures.
    recs = [table_record(rng, FULL_RATES, a, S_TRUE, B_TRUE, noise=0.1, t0=100.0 * i, source=a,
                         temp=((10.0 * i + 15, 10.0 * i + 25), coeffs, 30.0)) for i, a in enumerate(AXES)]
    cal = calibrate(recs, "full")
    assert cal.temp_degree == degree
    # The fit is about its own reference temperature: compare the bias polynomial itself.
    temps = np.linspace(15, 45, 7)
    fitted = cal.bias + ((temps[:, None] - cal.temp_ref_c) ** np.arange(1, degree + 1)) @ cal.temp_coeffs.T
    truth = B_TRUE + ((temps[:, None] - 30.0) ** np.arange(1, degree + 1)) @ np.asarray(coeffs).T
    assert fitted == pytest.approx(truth, abs=0.05)
    assert any(f"degree {degree} chosen" in n for n in cal.notes)


def test_constant_temperature_gives_no_temperature_model(rng):
    recs = [table_record(rng, FULL_RATES, a, S_TRUE, B_TRUE, t0=100.0 * i, temp=((25.0, 25.0), [[0.0]] * 3, 25.0))
            for i, a in enumerate(AXES)]
    cal = calibrate(recs, "full")
    assert cal.temp_degree == 0 and any("no temperature model" in n for n in cal.notes)


def test_an_insignificant_g_sensitivity_is_left_out_with_its_p_values(rng):
    six = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    cal = calibrate(orientation_records(rng, np.zeros((3, 3)), six), "full")
    assert cal.g_sensitivity is None
    assert any("not significant (Wald p =" in n for n in cal.notes)
    forced = calibrate(orientation_records(rng, np.zeros((3, 3)), six), "full", g_sensitivity="on")
    assert forced.g_sensitivity is not None
