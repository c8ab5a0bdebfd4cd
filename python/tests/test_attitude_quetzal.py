"""Quetzal's attitude estimator (method "quetzal") against real data and analytic signals; against the C
core and on bad input in test_attitude_quetzal_binding.py.

Real data: the six shared trials of BROAD (D. Laidig, M. Caruso, A. Cereatti, T. Seel, "BROAD - A
Benchmark for Robust Inertial Orientation Estimation", Data 6(7):72, 2021, doi:10.3390/data6070072;
CC BY 4.0), read from <repo>/../shared/data/broad. The synthetic truths come from scipy's Rotation
and scipy.signal's analog Butterworth filter, never from the estimator itself.
"""

import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from attitude_helpers import UP_NED, G, errors_deg, static_log
from scipy import signal
from scipy.spatial.transform import Rotation

from quetzal import attitude

BROAD = Path(os.environ.get("QZ_BROAD_DIR") or Path(__file__).resolve().parents[3] / "shared" / "data" / "broad")
TAU_ACC = attitude.QuetzalSettings().tau_acc_s
# What a vehicle relies on (bias at rest, a wrong start, convergence) is checked with its tune too.
TUNES = {"general": attitude.QuetzalSettings(), "flight": attitude.QuetzalSettings.flight()}


# --- Real data ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def broad_rmse():
    trials = sorted(BROAD.glob("*.mat"))
    if not trials:
        pytest.skip(f"BROAD trials not found in {BROAD}")
    enu_to_ned = Rotation.from_quat([np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0])  # [x,y,z,w]: half turn about (1,1,0)
    rmse = {}
    for path in trials:
        d = scipy.io.loadmat(path)
        q = attitude.estimate(d["imu_gyr"], d["imu_acc"], float(d["sampling_rate"].item()))
        ref = d["opt_quat"]
        use = (d["movement"].ravel() == 1) & np.isfinite(ref).all(axis=1)
        inc, _ = errors_deg(q[use], enu_to_ned * Rotation.from_quat(ref[use][:, [1, 2, 3, 0]]))
        rmse[path.name[:2]] = float(np.sqrt(np.mean(inc ** 2)))
    print("BROAD inclination RMSE, deg:", {k: round(v, 3) for k, v in rmse.items()},
          f"mean {np.mean(list(rmse.values())):.3f}")
    return rmse


def test_broad_every_trial_within_2_deg_and_mean_within_1_deg_with_defaults(broad_rmse):
    assert len(broad_rmse) == 6
    assert max(broad_rmse.values()) <= 2.0, broad_rmse
    assert np.mean(list(broad_rmse.values())) <= 1.0, broad_rmse


# --- Synthetic, analytic truths ----------------------------------------------------------------

@pytest.mark.parametrize("latency_s", [0.0, 0.005])
def test_constant_skew_rotation_matches_scipy_truth_in_ned(latency_s):
    rate, w = 200.0, np.array([0.4, -0.8, 0.6])  # rad/s, body axes
    t = np.arange(int(20 * rate)) / rate
    start = Rotation.from_euler("ZYX", [0.7, 0.4, -0.9])
    truth = start * Rotation.from_rotvec(np.outer(t, w))
    gyr, acc = np.tile(w, (len(t), 1)), truth.inv().apply(UP_NED)

    r = attitude.estimate_full(gyr, acc, rate, latency_s=latency_s)

    # The output is predicted latency_s ahead along the rate; only the heading offset is free.
    inc, head = errors_deg(r.q, start * Rotation.from_rotvec(np.outer(t + latency_s, w)))
    assert inc.max() < 0.01 and np.abs(head - head[0]).max() < 0.01
    assert np.abs(r.euler[:, 1:] - Rotation.from_quat(r.q[:, [1, 2, 3, 0]]).as_euler("ZYX")[:, 1:]).max() < 1e-5


@pytest.mark.parametrize("tune", TUNES)
def test_1_deg_s_gyro_bias_at_rest_is_learnt_within_0_05_deg_s_in_30_s(rng, tune):
    rate, bias = 200.0, np.radians([1.0, 1.0, 1.0])
    gyr, acc = static_log(Rotation.from_euler("ZYX", [0.2, 0.3, -0.2]), int(30 * rate), rng,
                          gyr_noise=np.radians(0.05), acc_noise=0.02)

    r = attitude.estimate_full(gyr + bias, acc, rate, **dataclasses.asdict(TUNES[tune]))

    assert r.rest[-1] and np.abs(np.degrees(r.bias[-1] - bias)).max() < 0.05


@pytest.mark.parametrize("tune", TUNES)
@pytest.mark.parametrize("tilt_deg", [10.0, 90.0, 170.0])
def test_tilt_unseen_by_the_gyro_is_corrected_within_the_butterworth_envelope(tilt_deg, tune):
    # Level for 2 s, then the sensor is tilted while the gyro reads 0: the estimate starts wrong by
    # tilt_deg. Its vertical is the direction of the filtered specific force, so the error follows the
    # step response of the 2nd-order Butterworth (wn = sqrt(2)/tau, zeta = 1/sqrt(2)):
    # e^(-t/tau) (cos(t/tau) + sin(t/tau)) of the tilt, inside the envelope sqrt(2) e^(-t/tau).
    # Without rotation tau is tau_acc_s in either tune.
    rate, k0, tau = 200.0, 400, TUNES[tune].tau_acc_s
    tilted = Rotation.from_rotvec(np.radians(tilt_deg) * np.array([0.6, 0.8, 0.0]))
    gyr, acc = static_log(Rotation.identity(), k0 + int(10 * tau * rate))
    acc[k0:] = tilted.inv().apply(UP_NED)

    r = attitude.estimate_full(gyr, acc, rate, **dataclasses.asdict(TUNES[tune]))

    inc, _ = errors_deg(r.q[k0:], Rotation.concatenate([tilted] * (len(gyr) - k0)))
    t = np.arange(len(inc)) / rate
    late = t >= 3 * tau
    assert (inc[late] <= tilt_deg * np.sqrt(2) * np.exp(-t[late] / tau) + 0.05).all()
    assert inc[t >= 5 * tau].max() < 0.01 * tilt_deg + 0.05
    assert not r.converged[int(2 * tau * rate) - 2] and r.converged[int(2 * tau * rate) + 1]


@pytest.mark.parametrize("accel_mps2, duration_s", [(2.0, 2.0), (5.0, 1.0)])
def test_level_flight_acceleration_tilts_no_more_than_the_filter_lets_through(accel_mps2, duration_s):
    # Level, no rotation: the quasi-inertial frame is the earth frame, so the filter sees the specific
    # force (a(t), 0, -g) as it is. Its vertical stays g and its horizontal part is a * r(t), r the
    # Butterworth's response to the push; the estimate tilts by atan(a max r / g). 2 m/s^2 for 2 s
    # lets 0.21 of the push through at tau 6 s (2.5 deg; 0.41 and 4.8 deg at 3 s), where the raw
    # accelerometer would say 11.5 deg. Without rotation tau is tau_acc_s.
    rate, k0 = 200.0, 1000
    gyr, acc = static_log(Rotation.identity(), int(40 * rate))
    push = np.zeros(len(acc))
    push[k0:k0 + int(duration_s * rate)] = 1.0
    acc[:, 0] += accel_mps2 * push

    r = attitude.estimate_full(gyr, acc, rate)

    wn = np.sqrt(2) / TAU_ACC
    _, response, _ = signal.lsim(signal.butter(2, wn, analog=True), push, np.arange(len(push)) / rate)
    bound = np.degrees(np.arctan(accel_mps2 * response.max() / G))
    inc, _ = errors_deg(r.q, Rotation.identity(len(acc)))
    assert inc.max() <= 1.02 * bound + 0.01  # 2 %: Euler integration at fs / fc ~ 2700, float32


def test_bad_samples_are_flagged_and_leave_the_state_finite_and_unchanged(rng):
    rate = 100.0
    truth = Rotation.from_euler("ZYX", [0.5, -0.3, 0.4])
    gyr, acc = static_log(truth, 1000, rng, gyr_noise=1e-3, acc_noise=0.01)
    bad_gyr = {200: np.nan, 300: 40.0, 301: np.inf, 600: np.nan}  # 40 rad/s: past the 34.9 rad/s range
    bad_acc = {0: np.nan, 1: 0.0, 400: np.nan, 500: 1e4, 600: np.nan, 700: np.inf}
    for k, v in bad_gyr.items():
        gyr[k] = [v, 0.0, 0.0]
    for k, v in bad_acc.items():
        acc[k] = [v, v, v] if v == 0.0 or np.isnan(v) else [v, 0.0, 0.0]

    r = attitude.estimate_full(gyr, acc, rate)

    assert all(np.isfinite(a).all() for a in (r.q, r.euler, r.bias))
    assert set(np.flatnonzero(r.rejected_gyro)) == set(bad_gyr)
    assert set(np.flatnonzero(r.rejected_acc)) == set(bad_acc)
    steps = Rotation.from_quat(r.q[3:, [1, 2, 3, 0]]) * Rotation.from_quat(r.q[2:-1, [1, 2, 3, 0]]).inv()
    assert np.degrees(steps.magnitude()).max() < 0.01
    assert errors_deg(r.q[-1:], truth)[0][0] < 0.1


def test_a_saturated_acc_sample_is_rejected_and_one_far_from_g_is_kept():
    gyr, acc = static_log(Rotation.identity(), 300)
    acc[200] = [0.0, 0.0, -20.0]      # a shock: | |a| - g | = 10 m/s^2, still a specific force
    acc[250] = [0.0, 0.0, -200.0]     # beyond the 16 g range: saturated

    r = attitude.estimate_full(gyr, acc, 100.0)

    assert not r.rejected_acc[200] and r.rejected_acc[250]


def test_a_constant_spin_about_the_vertical_is_not_taken_for_rest():
    # The paper's rate table at 50 deg/s: the accelerometer is constant, the gyro too.
    gyr, acc = static_log(Rotation.identity(), 6000)
    gyr[:, 2] = np.radians(50.0)

    r = attitude.estimate_full(gyr, acc, 100.0)

    assert not r.rest.any() and np.degrees(np.abs(r.bias).max()) < 0.1

