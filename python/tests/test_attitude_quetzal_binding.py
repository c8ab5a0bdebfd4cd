"""Quetzal's attitude estimator (method "quetzal") through its binding: the batch against the C core's
single updates, the settings against the C struct and its checks, and bad input as one-line errors.
"""

import dataclasses
import math

import numpy as np
import pytest
from attitude_helpers import UP_NED, static_log
from scipy.spatial.transform import Rotation

from quetzal import attitude
from quetzal.core import ffi, lib


def test_batch_is_bit_identical_to_a_loop_of_single_updates(rng):
    # Two code paths over the same C functions, so any difference is a binding bug; the signal only
    # needs to exercise rest, motion, rejection and non-default settings (gyr is not exact here).
    rate, n = 250.0, 600
    t = np.arange(n) / rate
    m = np.maximum(t - 0.8, 0.0)  # at rest for 0.8 s, then moving
    truth = Rotation.from_rotvec(np.stack([0.8 * np.sin(2 * m), 0.5 * np.sin(3 * m), 0.3 * m], axis=1))
    gyr = np.gradient(truth.as_rotvec(), t, axis=0) + rng.normal(0, 0.005, (n, 3))
    acc = truth.inv().apply(UP_NED) + rng.normal(0, 0.3, (n, 3))
    gyr[100], acc[150], acc[151] = np.nan, 0.0, np.nan
    chosen = dict(tau_acc_s=0.5, bias_tau_motion_s=20.0, rest_time_s=0.1, rest_acc_mps2=2.0, latency_s=0.004)

    r = attitude.estimate_full(gyr, acc, rate, **chosen)

    c = ffi.new("QzAhrsSettings *", lib.qz_ahrs_default_settings())
    for name, value in chosen.items():
        setattr(c, name, value)
    ahrs = ffi.new("QzAhrs *")
    assert lib.qz_ahrs_init(ahrs, c, 1.0 / rate) == lib.QZ_OK
    q, bias, flags = [], [], []
    for g, f in zip(gyr.astype(np.float32), acc.astype(np.float32)):
        lib.qz_ahrs_update(ahrs, ffi.new("QzVec3 *", g.tolist())[0], ffi.new("QzVec3 *", f.tolist())[0])
        o = lib.qz_ahrs_quat(ahrs)
        q.append([o.w, o.x, o.y, o.z])
        bias.append([ahrs.bias.x, ahrs.bias.y, ahrs.bias.z])
        flags.append(ahrs.flags | 4 * lib.qz_ahrs_at_rest(ahrs) | 8 * lib.qz_ahrs_converged(ahrs))
    flags = np.array(flags)
    assert np.array_equal(r.q, np.array(q, np.float32)) and np.array_equal(r.bias, np.array(bias, np.float32))
    assert np.array_equal(r.rejected_acc, flags & 1 > 0) and np.array_equal(r.rejected_gyro, flags & 2 > 0)
    assert np.array_equal(r.rest, flags & 4 > 0) and np.array_equal(r.converged, flags & 8 > 0)
    assert r.rest.any() and not r.rest.all()  # the log exercises both branches of the bias update
    assert np.array_equal(attitude.estimate(gyr, acc, rate, **chosen), r.q)


def test_settings_mirror_the_c_struct_and_its_defaults():
    c_fields = ffi.typeof("QzAhrsSettings").fields
    assert [f.name for f in dataclasses.fields(attitude.QuetzalSettings)] == [name for name, _ in c_fields]
    assert all(field.type.cname == "float" for _, field in c_fields)
    for ours, theirs in ((attitude.QuetzalSettings(), lib.qz_ahrs_default_settings()),
                         (attitude.QuetzalSettings.flight(), lib.qz_ahrs_flight_settings())):
        assert all(getattr(ours, name) == getattr(theirs, name) for name, _ in c_fields)
    assert attitude.DEFAULT_METHOD == "quetzal" and attitude.methods()["quetzal"] is attitude.QuetzalSettings


@pytest.mark.parametrize("name", [f.name for f in dataclasses.fields(attitude.QuetzalSettings)])
def test_python_accepts_a_setting_exactly_when_qz_ahrs_init_does(name):
    for value in (-1.0, 0.0, 1e-3, 0.1, 0.1001, 1e3, math.nan, math.inf):
        c = ffi.new("QzAhrsSettings *", lib.qz_ahrs_default_settings())
        setattr(c, name, value)
        c_ok = lib.qz_ahrs_init(ffi.new("QzAhrs *"), c, 1e-4) == lib.QZ_OK
        try:
            attitude.QuetzalSettings(**{name: value})
            py_ok = True
        except ValueError:
            py_ok = False
        assert py_ok == c_ok, (name, value)


@pytest.mark.parametrize("kwargs, message", [
    ({"tau_acc": 3.0}, "unknown setting.*tau_acc for method 'quetzal'; valid settings: tau_acc_s"),
    ({"tau_acc_s": "3"}, r"tau_acc_s must be a finite number in \(0, inf\) s"),
    ({"tau_acc_s": True}, "tau_acc_s must be a finite number"),
    ({"tau_acc_s": math.nan}, "tau_acc_s must be a finite number"),
    ({"tau_acc_s": 1e39}, "tau_acc_s must be a finite number"),
    ({"bias_max_rad_s": -0.1}, r"bias_max_rad_s must be in \[0, inf\) rad/s"),
    ({"rest_acc_mps2": 0.0}, r"rest_acc_mps2 must be in \(0, inf\) m/s\^2"),
    ({"latency_s": 0.2}, r"latency_s must be in \[0, 0.1\] s"),
    ({"tau_acc_s": 0.01}, r"tau_acc_s must be at least 2 sample periods \(2 / rate_hz = 0.02 s\)"),  # C refuses
    ({"rate_hz": 0.5}, "rate_hz must be at least 1 Hz"),  # C refuses
    ({"acc": None}, "method 'quetzal' needs the accelerometer"),
])
def test_bad_settings_are_one_line_value_errors(kwargs, message):
    log = {"gyr": np.zeros((5, 3)), "acc": np.tile(UP_NED, (5, 1)), "rate_hz": 100.0}
    log.update((k, kwargs.pop(k)) for k in list(kwargs) if k in log)
    with pytest.raises(ValueError, match=message) as info:
        attitude.estimate(log["gyr"], log["acc"], log["rate_hz"], **kwargs)
    assert "\n" not in str(info.value)
    with pytest.raises(ValueError, match=message):
        attitude.estimate_full(log["gyr"], log["acc"], log["rate_hz"], **kwargs)


@pytest.mark.parametrize("gyr, acc", [
    (np.zeros((10, 2)), np.zeros((10, 3))),
    (np.zeros((2, 10, 3)), np.zeros((20, 3))),
    (np.zeros(3), np.zeros(3)),
    (np.zeros((10, 3)), np.zeros((9, 3))),
    (np.zeros((10, 3)), np.zeros((10, 3, 1))),
    (np.full((10, 3), "x"), np.zeros((10, 3))),
    (np.zeros((10, 3)), np.zeros((10, 3), complex)),
    ([[0, 0, 0], [0, 0]], np.zeros((2, 3))),
])
def test_bad_logs_are_one_line_value_errors(gyr, acc):
    for run in (attitude.estimate, attitude.estimate_full):
        with pytest.raises(ValueError) as info:
            run(gyr, acc, 100.0)
        assert "\n" not in str(info.value)


def test_full_result_is_frozen_with_documented_shapes_and_nan_rows_are_accepted():
    gyr, acc = static_log(Rotation.identity(), 50)
    gyr[10] = np.nan

    r = attitude.estimate_full(gyr, acc, 100.0)
    empty = attitude.estimate_full(np.zeros((0, 3)), np.zeros((0, 3)), 100.0)

    assert r.q.shape == (50, 4) and r.euler.shape == r.bias.shape == (50, 3) and r.q.dtype == np.float64
    assert all(a.shape == (50,) and a.dtype == bool for a in (r.rest, r.converged, r.rejected_gyro, r.rejected_acc))
    assert r.rejected_gyro[10] and r.settings == attitude.QuetzalSettings() and r.rate_hz == 100.0
    assert empty.q.shape == (0, 4) and empty.euler.shape == (0, 3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.q = None
    with pytest.raises(ValueError):
        r.q[0, 0] = 2.0
