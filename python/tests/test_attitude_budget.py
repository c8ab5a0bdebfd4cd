"""`quetzal bench attitude-budget`: the reference's rates, delays and the gyro fit against analytic
motions and scipy's rotations, and the budget on an exact synthetic IMU, where every source of error
but the estimator's own is absent. Data format: BROAD (Laidig et al., Data 6(7):72, 2021,
doi:10.3390/data6070072, CC BY 4.0); the real trials are only read by the last test."""

import json
import os
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from scipy.spatial.transform import Rotation

from quetzal.bench import attitude_budget as budget
from quetzal.bench import broad
from quetzal.cli import main

BROAD_DIR = Path(os.environ.get("QZ_BROAD_DIR") or Path(__file__).resolve().parents[3] / "shared" / "data" / "broad")
RATE = 250.0


def wxyz(rotation):
    return rotation.as_quat()[..., [3, 0, 1, 2]]


def angles(t):
    """Three smooth 3-2-1 angles (rad), each a sum of two sines: a tumbling, wobbling body."""
    return np.stack([0.8 * np.sin(0.31 * t) + 0.3 * np.sin(1.7 * t + 1.0),
                     0.5 * np.sin(0.53 * t + 0.4) + 0.2 * np.sin(2.3 * t),
                     0.6 * np.sin(0.41 * t + 2.0) + 0.25 * np.sin(1.9 * t + 0.3)], axis=-1)


def attitude_at(t):
    return Rotation.from_euler("ZYX", angles(np.asarray(t, dtype=float)))


def mean_rates(t, rate_hz, fine=40):
    """The exact mean body rate over each interval (t - 1/rate_hz, t]: the rotation across it."""
    dt = 1.0 / rate_hz
    return (attitude_at(t - dt).inv() * attitude_at(t)).as_rotvec() / dt


def test_body_rates_of_a_constant_rotation_and_their_integral(rng):
    w = rng.normal(size=3)
    q = wxyz(Rotation.from_rotvec(np.arange(60)[:, None] / RATE * w))
    q[30] = np.nan
    r = budget.body_rates(q, RATE)
    assert np.isnan(r[[0, 30, 31]]).all()
    np.testing.assert_allclose(r[np.isfinite(r).all(axis=1)], np.tile(w, (57, 1)), rtol=1e-9)
    # Integrated one interval at a time (scipy composes), a tumbling motion's rates give it back.
    t = np.arange(500) / RATE
    ref = attitude_at(t)
    rates = budget.body_rates(wxyz(ref), RATE)
    rebuilt = ref[0]
    for k in range(1, 500):
        rebuilt = rebuilt * Rotation.from_rotvec(rates[k] / RATE)
    assert (rebuilt.inv() * ref[-1]).magnitude() < 1e-9


def test_delayed_shifts_a_ramp_by_a_fraction_of_a_sample():
    x = np.arange(20.0)[:, None] * [1.0, -2.0]
    np.testing.assert_allclose(budget.delayed(x, 0.3)[5:15], x[5:15] - 0.3 * np.array([1.0, -2.0]))
    np.testing.assert_allclose(budget.delayed(x, -1.75)[5:15], x[5:15] + 1.75 * np.array([1.0, -2.0]))


def test_reference_delayed_is_the_attitude_that_much_earlier():
    t = np.arange(2000) / RATE
    for delay in (0.0024, 0.0113, -0.0093):  # a lead too
        got = budget.reference_delayed(wxyz(attitude_at(t)), RATE, delay)
        ok = np.isfinite(got).all(axis=1)
        assert ok.sum() >= 1995 and ok[1000]
        err = (Rotation.from_quat(got[ok][:, [1, 2, 3, 0]]).inv() * attitude_at(t[ok] - delay)).magnitude()
        assert err.max() < 2e-5  # slerp against the true curve between 4 ms samples


def test_fit_gyro_recovers_a_scale_matrix_and_a_bias(rng):
    t = np.arange(int(60 * RATE)) / RATE
    delay = 0.0042
    a_true = np.eye(3) + rng.normal(scale=0.003, size=(3, 3))
    b_true = np.radians([0.2, -0.1, 0.3])
    # A centred sample: the mean rate over the interval centred on t - delay.
    gyr = mean_rates(t - delay + 0.5 / RATE, RATE) @ a_true.T + b_true
    trial = broad.Trial("fit", RATE, gyr, np.zeros_like(gyr), wxyz(attitude_at(t)), np.ones(len(t), bool))
    a, b = budget.fit_gyro(trial, delay)
    np.testing.assert_allclose(a, a_true, atol=2e-5)
    np.testing.assert_allclose(b, b_true, atol=2e-5)


def synthetic_trial(rate, seconds, acc_delay_s=0.0):
    """An exact IMU on a tumbling body that also swings through 0.3 m: interval-mean gyro samples,
    point accelerometer samples acc_delay_s late, the reference at its own times."""
    t = np.arange(int(rate * seconds)) / rate
    pos = 0.3 * np.stack([np.sin(1.1 * t), np.cos(0.7 * t), 0.5 * np.sin(1.3 * t + 1.0)], axis=1)
    acc_earth = -0.3 * np.stack([1.1 ** 2 * np.sin(1.1 * (t - acc_delay_s)), 0.7 ** 2 * np.cos(0.7 * (t - acc_delay_s)),
                                 0.5 * 1.3 ** 2 * np.sin(1.3 * (t - acc_delay_s) + 1.0)], axis=1)
    acc = attitude_at(t - acc_delay_s).inv().apply(acc_earth + [0.0, 0.0, 9.81])
    return broad.Trial("synthetic", rate, mean_rates(t, rate), acc, wxyz(attitude_at(t)),
                       (t > 2.0) & (t < seconds - 2.0), pos)


def test_accelerometer_delay_matches_the_delay_put_in():
    for delay in (0.0, 0.0026):
        trial = synthetic_trial(RATE, 40.0, delay)
        assert budget.accelerometer_delay(trial) == pytest.approx(delay, abs=0.15 / RATE)


def test_budget_of_an_exact_imu_leaves_only_the_estimator():
    r = budget.trial_budget(synthetic_trial(RATE, 60.0))
    # Interval means are centred half a sample early; the estimator's attitude is not late at all.
    assert r.gyro_delay_ms == pytest.approx(500.0 / RATE, abs=0.3) and abs(r.acc_delay_ms) < 0.6
    np.testing.assert_allclose(r.gyro_scale, 1.0, atol=1e-3)
    np.testing.assert_allclose(r.gyro_bias_dps, 0.0, atol=1e-3)
    e = r.inclination_rmse_deg
    assert e["exact_late"] < 0.02
    # With no sensor error, only the 0.3 m swing's linear accelerations through the filter are left:
    # the runs of one tune agree (the ideal runs keep tau_acc at 6 s, the general tune shortens it
    # while the body turns, which passes more of the swing), and all are small.
    for key in ("latency", "calibrated"):
        assert e[key] == pytest.approx(e["shipped"], abs=0.01), key
    assert e["ideal_gyro_late"] == pytest.approx(e["ideal_gyro"], abs=0.01)
    assert e["ideal_gyro"] < e["shipped"] < 0.5


def test_command_prints_the_table_and_writes_json(tmp_path, capsys):
    folder = tmp_path / "data"
    folder.mkdir()
    tr = synthetic_trial(100.0, 30.0)
    scipy.io.savemat(folder / "01_synthetic.mat", {
        "imu_gyr": tr.gyr, "imu_acc": tr.acc, "opt_quat": tr.quat, "opt_pos": tr.pos,
        "sampling_rate": np.array([[100.0]]), "movement": tr.movement.astype(np.uint8)[:, None]})
    js = tmp_path / "b.json"
    assert main(["bench", "attitude-budget", "--data", str(folder), "--json", str(js)]) == 0
    out = capsys.readouterr().out
    assert "Attitude error budget" in out and "ideal_gyro_late" in out and "CC BY 4.0" in out
    doc = json.loads(js.read_text())
    assert set(doc["mean"]) == {key for key, _ in budget.ROWS} and len(doc["trials"]) == 1
    assert main(["bench", "attitude-budget", "--data", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("quetzal: error:")


@pytest.mark.skipif(not (BROAD_DIR / "21_undisturbed_fast_combined.mat").exists(), reason="no shared BROAD data")
def test_on_broad_both_sensors_lag_the_reference_alike():
    # docs/attitude-evaluation.md: the IMU as a whole is late against the optical reference. The
    # gyro's attitude (its centred delay less half a sample) and the accelerometer agree to 1 ms.
    for path in broad.find_trials(BROAD_DIR)[:3]:
        trial = broad.load_trial(path)
        gyro_late = broad.measure_delay(trial.gyr, trial.quat, trial.rate_hz) - 0.5 / trial.rate_hz
        acc_late = budget.accelerometer_delay(trial)
        assert 0.001 < gyro_late < 0.004 and abs(acc_late - gyro_late) < 0.001, trial.name
