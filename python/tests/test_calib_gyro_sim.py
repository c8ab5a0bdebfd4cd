"""Gyro calibration of the simulator's rate table: plateaus, the paper's fit within the ADC quantisation,
the simulated misalignment, and the C core's conversion with the fitted constants."""

import math

import numpy as np
import pytest
from calib_gyro_helpers import (
    AXES,
    B_TRUE,
    COUNTS_PER_DPS,
    PAPER_B,
    PAPER_M,
    S_TRUE,
    ZERO_COUNTS,
    full_records,
    sim_record,
    table_scenario,
)

from quetzal.calib import calibrate, find_plateaus


def test_plateaus_of_a_simulated_rate_table_run_are_the_profile_steps(tmp_path):
    rec, _ = sim_record(tmp_path, table_scenario())
    plateaus = find_plateaus(rec)
    assert [p.kind for p in plateaus] == ["rest", "x", "x"]
    for p, (start, end), rate in zip(plateaus, [(0, 5), (5, 10), (10, 15)], (0.0, 10.0, 20.0)):
        assert p.ref_dps == pytest.approx([rate, 0, 0], abs=0.2)
        assert start + 0.5 <= p.t_start_s and p.t_end_s <= end - 0.5 + 0.02  # the step is seen one tick late
        assert p.t_end_s - p.t_start_s > 2.0


def quantisation_bound(rates, counts_error):
    """Largest slope and intercept errors of a line fit when each point is off by up to counts_error."""
    x = np.asarray(rates, float)
    c = (x - x.mean()) / np.sum((x - x.mean()) ** 2)  # slope = c . y
    d = 1 / len(x) - x.mean() * c                    # intercept = d . y
    return np.sum(np.abs(c)) * counts_error, np.sum(np.abs(d)) * counts_error


def to_reading(m_counts, b_counts):
    """A fit in counts to the reading's deg/s through the nominal chain (docs/sensors.md)."""
    return m_counts / COUNTS_PER_DPS, (b_counts - ZERO_COUNTS) / COUNTS_PER_DPS


def test_paper_fit_of_a_simulated_run_finds_the_simulated_gyro_within_the_adc_quantisation(tmp_path):
    rec, _ = sim_record(tmp_path, table_scenario())  # the default gyro: the paper's m and b
    cal = calibrate(rec, "paper")
    assert cal.axes == "x"
    m, b = to_reading(cal.lines[0].m, cal.lines[0].b)
    # Half a count per plateau mean (a mean of rounded values is off by at most that), plus 4 sigma of
    # the noise on a plateau mean (0.5 deg/s per sample over 400 samples) and 3 sigma of the bias random
    # walk (0.005 deg/s/sqrt(s) over 15 s).
    per_point = 0.5 + COUNTS_PER_DPS * (4 * 0.5 / math.sqrt(400) + 3 * 0.005 * math.sqrt(15))
    dm, db = quantisation_bound([0, 10, 20], per_point)
    assert abs(m - PAPER_M[0]) <= dm / COUNTS_PER_DPS and abs(b - PAPER_B[0]) <= db / COUNTS_PER_DPS
    assert np.isnan(cal.matrix[1, 1]) and np.isfinite(cal.bias[1])  # y and z never turn: scale not calibrated


def test_paper_fit_of_a_dithered_simulated_run_is_much_tighter(tmp_path):
    # 0.2 deg/s/sqrt(Hz) at 100 Hz is 1.2 counts rms: enough noise to average the quantisation away,
    # so the error is the noise of the plateau means, propagated through the line fit.
    gyro = {"noise_density": 0.2, "bias_rw_density": 0.0}
    profile = [{"t_s": 4.0 * k, "rate_dps": 10.0 * k} for k in range(6)]
    rec, _ = sim_record(tmp_path, table_scenario(gyro=gyro, profile=profile, duration=24.0))
    cal = calibrate(rec, "paper")
    pts = [p for p in cal.plateaus if p.kind in ("rest", "x")]
    x, sem = np.array([p.ref_dps[0] for p in pts]), np.array([p.raw_sem[0] for p in pts])
    c = (x - x.mean()) / np.sum((x - x.mean()) ** 2)
    d = 1 / len(x) - x.mean() * c
    m, b = to_reading(cal.lines[0].m, cal.lines[0].b)
    assert abs(m - PAPER_M[0]) < 4 * np.sqrt(np.sum((c * sem) ** 2)) / COUNTS_PER_DPS
    assert abs(b - PAPER_B[0]) < 4 * np.sqrt(np.sum((d * sem) ** 2)) / COUNTS_PER_DPS
    assert abs(m - PAPER_M[0]) < 0.01  # against 0.08 for the bound of the undithered run above


def test_full_model_finds_the_simulated_misalignment_in_counts(tmp_path):
    mis = [[0.0, 0.005, -0.004], [-0.003, 0.0, 0.006], [0.004, -0.005, 0.0]]
    gyro = {"noise_density": 0.2, "bias_rw_density": 0.0, "misalignment": mis}
    profile = [{"t_s": 4.0 * k, "rate_dps": r} for k, r in enumerate((0, 30, -30, 60, -60, 0))]
    recs = [sim_record(tmp_path, table_scenario(a, gyro, seed=20 + i, profile=profile, duration=24.0))[0]
            for i, a in enumerate(AXES)]
    cal = calibrate(recs, "full")
    s_true = COUNTS_PER_DPS * np.diag(PAPER_M) @ (np.eye(3) + np.array(mis))
    assert np.all(np.abs(cal.sensitivity - s_true) < 4 * cal.sensitivity_se)
    assert np.all(np.abs(cal.bias - (ZERO_COUNTS + COUNTS_PER_DPS * PAPER_B)) < 4 * cal.bias_se)
    assert any("3 orientation(s)" in n for n in cal.notes)  # x, y, z up: G not separable from the bias
    # The counts calibration in the firmware's reading units (docs/calibration.md), then the C core's
    # conversion of the logged counts: the table rate again, to within the noise of one sample.
    from quetzal.paper import convert_counts, gyro_settings

    c, z = 3.3 / 1023 / 0.002, 1.35 / 0.002
    settings = gyro_settings()
    for i in range(3):
        settings.cal_bias[i] = c * cal.bias[i] - z
        for j in range(3):
            settings.cal_matrix[i][j] = cal.matrix[i, j] / c
    rec = recs[1]
    _, rate = convert_counts(rec.raw[::5].astype(np.uint16), settings)
    err = np.degrees(rate) - rec.ref_dps[::5]
    assert np.all(np.abs(err.mean(axis=0)) < 4 * err.std(axis=0) / math.sqrt(len(err)))
    assert np.all(err.std(axis=0) < 1.2 * 2.0 / PAPER_M)  # 2 deg/s of noise per reading, over the scale


def test_full_model_in_readings_drives_the_c_core_to_the_table_rate(tmp_path, rng):
    from quetzal.paper import convert_counts, gyro_settings

    recs = full_records(rng, noise=0.3)
    cal = calibrate(recs, "full")
    settings = gyro_settings()
    for i in range(3):
        settings.cal_bias[i] = cal.bias[i]
        for j in range(3):
            settings.cal_matrix[i][j] = cal.matrix[i, j]
    # Plateau readings -> counts through the nominal chain -> the firmware's conversion.
    rest_and_40 = np.array([[0, 0, 0], [40, 0, 0], [0, -40, 0], [0, 0, 40]], float)
    counts = np.rint(ZERO_COUNTS + COUNTS_PER_DPS * (rest_and_40 @ S_TRUE.T + B_TRUE)).astype(np.uint16)
    _, rate = convert_counts(counts, settings)
    # Half a count on each axis (0.8 deg/s of reading) becomes up to 1.3 deg/s of rate, plus the fit's error.
    assert np.degrees(rate) == pytest.approx(rest_and_40, abs=0.5 / COUNTS_PER_DPS / PAPER_M.min() + 0.1)
