"""Gyro calibration, the paper's model: per-axis lines against scipy.stats.linregress, the paper's
printed fits (1.10)-(1.15) and the C core's qz_gyro front end."""

import math

import numpy as np
import pytest
from calib_gyro_helpers import AXES, PAPER_B, PAPER_M, PAPER_RATES, table_record
from scipy import stats

from quetzal.calib import calibrate, fit_line


def test_line_fit_matches_scipy_linregress(rng):
    x = np.linspace(0, 50, 11)
    y = 0.63 * x - 0.09 + rng.normal(0, 0.3, x.size)
    m, b, m_se, b_se, _ = fit_line(x, y)
    ref = stats.linregress(x, y)
    assert (m, b, m_se, b_se) == pytest.approx((ref.slope, ref.intercept, ref.stderr, ref.intercept_stderr), rel=1e-9)


def paper_records(rng, noise):
    """The paper's three runs (Fig. 9): 0..50 deg/s by 5 about each axis, 10 s steps at 10 Hz."""
    return [table_record(rng, PAPER_RATES, a, np.diag(PAPER_M), PAPER_B, dwell_s=10.0, rate_hz=10.0, noise=noise,
                         t0=200.0 * i, source=f"run-{a}") for i, a in enumerate(AXES)]


def test_paper_model_returns_the_papers_fits_from_noise_free_plateaus(rng):
    cal = calibrate(paper_records(rng, 0.0), "paper")
    assert [ln.m for ln in cal.lines] == pytest.approx(PAPER_M, abs=1e-9)
    assert [ln.b for ln in cal.lines] == pytest.approx(PAPER_B, abs=1e-9)
    assert [len(ln.rates_dps) for ln in cal.lines] == [11 + 2] * 3  # 11 steps, plus the rest steps of the other runs


def test_paper_model_returns_the_papers_fits_from_noisy_plateaus(rng):
    cal = calibrate(paper_records(rng, 0.16), "paper")  # the simulator's 10 Hz noise, 0.05 deg/s/sqrt(Hz)
    m, b = np.array([ln.m for ln in cal.lines]), np.array([ln.b for ln in cal.lines])
    m_se, b_se = np.array([ln.m_se for ln in cal.lines]), np.array([ln.b_se for ln in cal.lines])
    assert np.all(np.abs(m - PAPER_M) < 4 * m_se) and np.all(np.abs(b - PAPER_B) < 4 * b_se)
    assert np.all(m_se < 5e-4) and np.all(b_se < 0.02)
    assert np.round(m[:2], 2) == pytest.approx(PAPER_M[:2]) and round(m[2], 3) == pytest.approx(0.627)
    # (1.13)-(1.15): the gains are 1/m; the printed 1.5625 for y and 1.6129 for z are errata (seed-errata.md, 3).
    gains = np.array([ln.gain for ln in cal.lines])
    assert gains == pytest.approx([1.5625, 1.5873, 1.5949], abs=2e-3)
    assert abs(gains[1] - 1.5625) > 0.02 and abs(gains[2] - 1.6129) > 0.015
    assert cal.matrix == pytest.approx(np.diag(math.pi / 180 / m))
    assert cal.bias == pytest.approx(b)


def test_paper_calibration_is_what_the_c_core_sets_from_m_and_b(rng):
    from quetzal.paper import gyro_settings

    cal = calibrate(paper_records(rng, 0.16), "paper")
    settings = gyro_settings([ln.m for ln in cal.lines], [ln.b for ln in cal.lines])
    c_matrix = np.array([[settings.cal_matrix[i][j] for j in range(3)] for i in range(3)])
    assert c_matrix == pytest.approx(cal.matrix, rel=1e-6, abs=1e-9)
    assert [settings.cal_bias[i] for i in range(3)] == pytest.approx(cal.bias, rel=1e-6)
