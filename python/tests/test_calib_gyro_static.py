"""The boot-time gyro bias at rest (static_bias): the mean of still data, retries while moving, and its
refusals."""

import math

import numpy as np
import pytest

from quetzal.calib import static_bias


def test_static_bias_of_still_data_is_the_mean(rng):
    gyr = np.array([0.3, -0.1, 9.0]) + rng.normal(0, 0.3, (1000, 3))
    res = static_bias(gyr, 100.0)
    assert res.success and res.attempts == 1 and res.reason == ""
    assert res.bias_dps == pytest.approx([0.3, -0.1, 9.0], abs=4 * 0.3 / math.sqrt(200))


def test_static_bias_retries_until_the_motion_stops(rng):
    t = np.arange(1000) / 100.0
    gyr = rng.normal(0, 0.3, (1000, 3))
    gyr[:, 0] += np.where(t < 4.0, 20 * np.sin(2 * np.pi * t), 0.0)  # handled for the first 4 s
    res = static_bias(gyr, 100.0)
    assert res.success and res.attempts == 3 and res.window_start_s == pytest.approx(4.0)


def test_static_bias_of_moving_data_fails_after_the_retries_with_a_reason(rng):
    t = np.arange(2000) / 100.0
    gyr = rng.normal(0, 0.3, (2000, 3)) + np.stack([10 * np.sin(t), 0 * t, 0 * t], axis=1)
    res = static_bias(gyr, 100.0, retries=3)
    assert not res.success and res.attempts == 4 and np.all(np.isnan(res.bias_dps))
    assert "no still window in 4 attempt(s)" in res.reason and "moving: x" in res.reason


def test_static_bias_range_check_catches_a_single_bump(rng):
    gyr = rng.normal(0, 0.3, (200, 3))
    gyr[50, 1] += 8.0  # barely moves the std, but one sample strays 8 deg/s
    res = static_bias(gyr, 100.0, retries=0)
    assert not res.success and res.attempts == 1 and "moving: y" in res.reason and "range" in res.reason


def test_static_bias_reports_too_little_data_and_refuses_bad_arguments():
    res = static_bias(np.zeros((150, 3)), 100.0)
    assert not res.success and res.attempts == 0 and "only 1.5 s of data" in res.reason
    for kwargs in ({"rate_hz": 0.0}, {"rate_hz": 100.0, "window_s": -1}, {"rate_hz": 100.0, "retries": -1},
                   {"rate_hz": 100.0, "still_threshold_dps": float("nan")}):
        with pytest.raises(ValueError):
            static_bias(np.zeros((150, 3)), **kwargs)
    with pytest.raises(ValueError, match="shape"):
        static_bias(np.zeros((150, 2)), 100.0)
