"""The rotation-adaptive accelerometer time constant of Quetzal's estimator (tau_rate_ref_rad_s).

tau = tau_acc_s (1 + W / ref)^(-1/3), W the rotation rate about horizontal axes low-passed over
tau_acc_s (docs/attitude.md). It is on in the general tune (the default) and off in the flight
tune. The truths are analytic: scipy's Rotation for the motion, the Butterworth's lag of a slow turn
(tau, in time) for what a gyro scale error does, and the BROAD trials' optical reference for the
real-data bounds.
"""

import dataclasses
import math
import os
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from scipy.spatial.transform import Rotation

from quetzal import attitude
from quetzal.core import ffi, lib

G = 9.81
UP = np.array([0.0, 0.0, -G])  # specific force at rest in NED: it points up
BROAD = Path(os.environ.get("QZ_BROAD_DIR") or Path(__file__).resolve().parents[3] / "shared" / "data" / "broad")
FLIGHT = dataclasses.asdict(attitude.QuetzalSettings.flight())


def inclination_deg(q_wxyz, truth):
    x, y, z, w = (Rotation.from_quat(np.asarray(q_wxyz)[:, [1, 2, 3, 0]]) * truth.inv()).as_quat().T
    return np.degrees(2 * np.arccos(np.clip(np.sqrt(w * w + z * z), 0.0, 1.0)))


def tumble(axis, rate_rad_s, seconds, rate_hz, scale=0.0):
    """A turn at a constant rate about a fixed axis from level; the gyro reads (1 + scale) x the rate."""
    w = rate_rad_s * np.asarray(axis, float) / np.linalg.norm(axis)
    t = np.arange(int(seconds * rate_hz)) / rate_hz
    truth = Rotation.from_rotvec(np.outer(t, w))
    return np.tile((1.0 + scale) * w, (len(t), 1)), truth.inv().apply(UP), truth


def tau_after(gyr, acc, rate_hz, **settings):
    """qz_ahrs_tau_acc after the log, from a loop of single updates."""
    c = ffi.new("QzAhrsSettings *", lib.qz_ahrs_default_settings())
    for name, value in settings.items():
        setattr(c, name, value)
    ahrs = ffi.new("QzAhrs *")
    assert lib.qz_ahrs_init(ahrs, c, 1.0 / rate_hz) == lib.QZ_OK
    for g, f in zip(gyr.tolist(), acc.tolist()):
        lib.qz_ahrs_update(ahrs, g, f)
    return lib.qz_ahrs_tau_acc(ahrs)


@pytest.mark.parametrize("axis, horizontal", [((1.0, -1.0, 0.0), True), ((0.0, 0.0, 1.0), False)])
def test_tau_follows_the_formula_for_the_horizontal_rate_only(axis, horizontal):
    # 2.5 rad/s for 10 tau_acc: W has settled to the horizontal part of the rate (all of it, or none
    # for a turn about the vertical, which moves no gravity in the quasi-inertial frame).
    tau_acc, ref, rate = 4.0, 0.3, 2.5
    gyr, acc, _ = tumble(axis, rate, 10 * tau_acc, 100.0)

    tau = tau_after(gyr, acc, 100.0, tau_acc_s=tau_acc, tau_rate_ref_rad_s=ref)

    want = tau_acc * (1.0 + (rate if horizontal else 0.0) / ref) ** (-1.0 / 3.0)
    assert tau == pytest.approx(want, rel=2e-3)


def test_on_in_the_general_tune_and_off_in_the_flight_tune(rng):
    # docs/attitude.md: the general tune is tau_acc 6 s with a 10 deg/s reference; the flight tune is
    # the same with tau_acc 3 s and the adaptive time constant off.
    general, flight = attitude.QuetzalSettings(), attitude.QuetzalSettings.flight()
    assert general.tau_acc_s == 6.0 and general.tau_rate_ref_rad_s == pytest.approx(math.radians(10.0), rel=1e-6)
    assert flight == dataclasses.replace(general, tau_acc_s=3.0, tau_rate_ref_rad_s=0.0)
    gyr, acc, _ = tumble((1.0, 0.0, 0.0), 3.0, 10.0, 100.0)
    acc = acc + rng.normal(0.0, 0.5, acc.shape)
    # 10 s at 3 rad/s about a horizontal axis: W ~ 2.4 rad/s shortens tau to ~ 0.4 tau_acc when on.
    assert tau_after(gyr, acc, 100.0) < 0.5 * general.tau_acc_s
    assert tau_after(gyr, acc, 100.0, **FLIGHT) == flight.tau_acc_s
    assert np.array_equal(attitude.estimate(gyr, acc, 100.0, **FLIGHT),
                          attitude.estimate(gyr, acc, 100.0, tau_acc_s=3.0, tau_rate_ref_rad_s=0.0))


@pytest.mark.parametrize("ref", [0.0, 0.2])
def test_a_gyro_scale_error_tilts_the_estimate_by_its_drift_times_tau(ref):
    # Tumbling at 200 deg/s with a 0.3 % scale error, the quasi-inertial vertical turns at e w; the
    # Butterworth (wn = sqrt(2)/tau, zeta = 1/sqrt(2)) lags a slow turn by tau in time, so the tilt
    # settles at e w tau. In-motion bias estimation is off: about one body axis the error is a bias.
    e, w, tau_acc = 3e-3, math.radians(200.0), 3.0
    gyr, acc, truth = tumble((0.0, 1.0, 0.0), w, 40.0, 100.0, scale=e)

    q = attitude.estimate(gyr, acc, 100.0, tau_acc_s=tau_acc, tau_rate_ref_rad_s=ref, bias_tau_motion_s=0.0)

    tau = tau_acc * (1.0 + w / ref) ** (-1.0 / 3.0) if ref > 0 else tau_acc
    tilt = inclination_deg(q[-500:], truth[-500:])
    assert tilt.mean() == pytest.approx(math.degrees(e * w * tau), rel=0.03)


def test_exact_data_stay_exact_and_a_level_push_tilts_as_with_a_constant_tau():
    # A skew turn with a consistent gyro and accelerometer: any tau gives the truth.
    rate = 200.0
    t = np.arange(int(20 * rate)) / rate
    w = np.array([0.4, -0.8, 0.6])
    truth = Rotation.from_euler("ZYX", [0.7, 0.4, -0.9]) * Rotation.from_rotvec(np.outer(t, w))
    q = attitude.estimate(np.tile(w, (len(t), 1)), truth.inv().apply(UP), rate)  # the general tune: adaptive
    assert inclination_deg(q, truth).max() < 0.01
    # Without rotation W stays ~0 (only the in-motion bias estimate's tiny rates): a level push meets
    # tau_acc_s as the constant filter does, so its tilt bound (test_attitude_quetzal) carries over.
    gyr, acc = np.zeros((4000, 3)), np.tile(UP, (4000, 1))
    acc[1000:1400, 0] += 2.0
    constant = attitude.estimate(gyr, acc, rate, tau_rate_ref_rad_s=0.0)
    adaptive = attitude.estimate(gyr, acc, rate)
    level = Rotation.identity(len(acc))
    assert inclination_deg(constant, level).max() > 0.5
    assert np.abs(inclination_deg(adaptive, level) - inclination_deg(constant, level)).max() < 1e-3


def test_broad_trials_with_the_flight_tune_stay_within_the_test_bounds():
    # The general tune's BROAD bounds are test_attitude_quetzal's; the vehicle's tune keeps them too.
    trials = sorted(BROAD.glob("*.mat"))
    if not trials:
        pytest.skip(f"BROAD trials not found in {BROAD}")
    enu_to_ned = Rotation.from_quat([np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0])
    rmse = {}
    for path in trials:
        d = scipy.io.loadmat(path)
        q = attitude.estimate(d["imu_gyr"], d["imu_acc"], float(d["sampling_rate"].item()), **FLIGHT)
        ref = d["opt_quat"]
        use = (d["movement"].ravel() == 1) & np.isfinite(ref).all(axis=1)
        inc = inclination_deg(q[use], enu_to_ned * Rotation.from_quat(ref[use][:, [1, 2, 3, 0]]))
        rmse[path.name[:2]] = float(np.sqrt(np.mean(inc ** 2)))
    print("BROAD inclination RMSE with the flight tune", {k: round(v, 3) for k, v in rmse.items()})
    assert len(rmse) == 6 and max(rmse.values()) <= 2.0 and np.mean(list(rmse.values())) <= 1.0, rmse
