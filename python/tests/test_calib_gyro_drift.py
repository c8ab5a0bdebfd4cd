"""Gyro calibration with a wandering bias (gyro_drift.py): the random-walk bias model against brute-force
covariances and synthetic walks of known density."""

import math

import numpy as np
import pytest
from calib_gyro_helpers import AXES, B_TRUE, S_TRUE, full_records, table_record

from quetzal.calib import GyroCalibrationError, GyroRecord, calibrate, find_plateaus

DRIFT_RATES = (0.0, 30.0, 60.0, 0.0, -30.0, -60.0, 0.0)


def walk_records(rng, q, noise=0.5, rate_hz=20.0, dwell_s=20.0, s=S_TRUE, b=B_TRUE):
    """One run per axis; every run's bias starts at ``b`` and random-walks with density ``q`` (raw/sqrt(s))."""
    recs = []
    for i, a in enumerate(AXES):
        rec = table_record(rng, DRIFT_RATES, a, s, b, dwell_s=dwell_s, rate_hz=rate_hz, noise=noise, t0=500.0 * i,
                           source=f"walk-{a}")
        steps = q * math.sqrt(1.0 / rate_hz) * rng.standard_normal(rec.raw.shape)
        steps[0] = 0.0  # the walk starts at the turn-on bias on the first sample
        recs.append(GyroRecord(rec.t, rec.ref_dps, rec.raw + np.cumsum(steps, axis=0), "deg/s", source=rec.source))
    return recs


def test_block_covariances_are_the_brute_force_means_of_the_wiener_covariance(rng):
    from quetzal.calib.gyro_drift import make_blocks

    rec = walk_records(rng, 0.0)[0]
    items = [(0, rec, k, p) for k, p in enumerate(find_plateaus(rec))]
    blocks = make_blocks(items, block_s=3.0)
    row = 0
    for _, _, k, p in items:  # each plateau's samples, split as make_blocks splits them
        idx = np.flatnonzero((rec.t >= p.t_start_s) & (rec.t <= p.t_end_s))
        for part in np.array_split(idx, int(np.sum(blocks.plateau == k))):
            tau = rec.t[part] - rec.t[0]
            assert blocks.c[row] == pytest.approx(tau.mean(), rel=1e-12)
            assert blocks.d[row] == pytest.approx(np.minimum.outer(tau, tau).mean(), rel=1e-12)
            assert blocks.n[row] == len(part)
            row += 1
    assert row == len(blocks.n) and row > 2 * len(items)


def test_drift_fit_follows_a_random_walk_that_the_constant_bias_fit_mistakes_for_scale(rng):
    # 0.08 raw/sqrt(s) moves the bias by ~0.8 over a 140 s run, against 0.006 of white noise on a plateau mean.
    recs = walk_records(rng, 0.08)
    drift, constant = calibrate(recs, "full"), calibrate(recs, "full", drift="off")
    assert np.all(np.abs(drift.sensitivity - S_TRUE) < 4 * drift.sensitivity_se)
    assert np.all(np.abs(drift.bias - B_TRUE) < 4 * drift.bias_se)
    err_drift = np.abs(drift.sensitivity - S_TRUE).max()
    err_constant = np.abs(constant.sensitivity - S_TRUE).max()
    assert err_drift < 0.5 * err_constant
    note = next(n for n in drift.notes if n.startswith("bias model"))
    assert "random walk" in note and "turn-on" in note


def test_drift_fit_estimates_the_walk_and_its_standard_errors_cover_the_truth():
    z_s, z_b, q_est = [], [], []
    q = 0.03
    for seed in range(16):
        cal = calibrate(walk_records(np.random.default_rng(100 + seed), q), "full")
        z_s.append((cal.sensitivity - S_TRUE) / cal.sensitivity_se)
        z_b.append((cal.bias - B_TRUE) / cal.bias_se)
        note = next(n for n in cal.notes if n.startswith("bias model"))
        walk = note.split("random walk ")[1].split(" per")[0]
        q_est.append([float(v) for v in walk.split(", ")] * np.abs(np.diag(cal.sensitivity)))  # back to raw units
    for z in (z_s, z_b):
        assert 0.75 < np.sqrt(np.mean(np.square(z))) < 1.25
    assert np.mean(q_est) == pytest.approx(q, rel=0.15)


def test_without_a_walk_the_drift_fit_is_the_least_squares_fit(rng):
    recs = walk_records(rng, 0.0)
    drift, constant = calibrate(recs, "full"), calibrate(recs, "full", drift="off")
    assert np.all(np.abs(drift.sensitivity - constant.sensitivity) < 0.3 * constant.sensitivity_se)
    assert np.all(np.abs(drift.bias - constant.bias) < 0.3 * constant.bias_se)
    assert drift.sensitivity_se == pytest.approx(constant.sensitivity_se, rel=0.2)


def test_an_unknown_drift_mode_is_refused(rng):
    with pytest.raises(GyroCalibrationError, match="drift must be auto or off"):
        calibrate(full_records(rng), "full", drift="kalman")
