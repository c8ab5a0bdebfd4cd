"""The paper's RK4 attitude integrator against analytic attitudes and an independent numpy RK4."""

import numpy as np
import pytest
from conftest import rotation_error, scipy_rotation, wrap
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from quetzal import attitude
from quetzal.kinematics import SingularPitchError


def euler_rates_np(e, w):
    """(1.9) in float64, written out independently of the C core."""
    _, th, ph = e
    a = np.sin(ph) * w[1] + np.cos(ph) * w[2]
    return np.array([a / np.cos(th), np.cos(ph) * w[1] - np.sin(ph) * w[2], w[0] + np.tan(th) * a])


def paper_rk4_np(gyr, rate_hz, step_s, rates, initial):
    """qz_paper_attitude.h semantics: sample k is integrated over the interval ending at it,
    in ceil(dt / step_s) RK4 steps, with the rate held ("hold") or interpolated from the
    previous sample ("linear"; the first interval holds)."""
    dt = 1.0 / rate_hz
    steps = max(1, int(np.ceil(dt / step_s - 1e-4)))
    h = dt / steps
    e = np.array(initial, dtype=float)
    out = []
    for k, w_end in enumerate(gyr):
        w_start = gyr[k - 1] if (rates == "linear" and k > 0) else w_end
        # Called only within this sample's steps, so the late binding B023 warns of cannot bite.
        rate_at = lambda s: w_start + (w_end - w_start) * s  # noqa: E731, B023
        for i in range(steps):
            s0, s1 = i / steps, (i + 1) / steps
            k1 = euler_rates_np(e, rate_at(s0))
            k2 = euler_rates_np(e + 0.5 * h * k1, rate_at(0.5 * (s0 + s1)))
            k3 = euler_rates_np(e + 0.5 * h * k2, rate_at(0.5 * (s0 + s1)))
            k4 = euler_rates_np(e + h * k3, rate_at(s1))
            e = e + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(e.copy())
    return np.array(out)


def final_error_constant_rate(h, omega, initial, duration):
    n = int(round(duration / h))
    q = attitude.estimate(np.tile(omega, (n, 1)), None, 1.0 / h, method="paper", step_s=h, initial=initial)
    exact = scipy_rotation(*initial) * Rotation.from_rotvec(omega * n * h)
    return rotation_error(q[-1], exact)


def test_rk4_is_fourth_order_against_exact_constant_rate_attitude():
    # Constant body rate: the exact attitude is q0 * exp(omega t). Pitch stays below 45 deg.
    omega, initial = np.array([0.5, 0.3, 3.0]), (0.3, 0.2, -0.4)

    e1 = final_error_constant_rate(0.1, omega, initial, 4.0)
    e2 = final_error_constant_rate(0.05, omega, initial, 4.0)

    assert 1e-5 < e1 < 5e-3  # RK4 error well above float32 noise, so the ratio is meaningful
    assert 10 < e1 / e2 < 22


def test_estimate_returns_unit_body_to_ned_quaternions_per_sample():
    gyr = np.tile([0.2, -0.1, 0.4], (50, 1))

    q = attitude.estimate(gyr, None, 10.0, method="paper")

    assert q.shape == (50, 4) and q.dtype == np.float64
    assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-6)
    exact = Rotation.from_rotvec(np.outer(np.arange(1, 51) * 0.1, [0.2, -0.1, 0.4]))
    assert rotation_error(q, exact).max() < 1e-4


@pytest.mark.parametrize("rates", ["hold", "linear"])
def test_time_varying_rate_matches_independent_numpy_rk4(rates):
    t = np.arange(1, 101) * 0.1  # 10 Hz, sample k at the end of interval k
    gyr = np.stack([0.6 * np.sin(1.3 * t), 0.4 * np.cos(0.7 * t) + 0.1, 0.3 + 0.2 * t], axis=1)
    initial = (0.5, -0.2, 0.1)

    got = attitude.paper_euler(gyr, 10.0, step_s=0.05, rates=rates, initial=initial)

    expected = paper_rk4_np(gyr, 10.0, 0.05, rates, initial)
    assert_allclose(wrap(got - expected), 0.0, atol=1e-4)
    q = attitude.estimate(gyr, None, 10.0, method="paper", step_s=0.05, rates=rates, initial=initial)
    assert rotation_error(q, scipy_rotation(*expected.T)).max() < 1e-4


def test_hold_and_linear_differ_for_a_changing_rate():
    gyr = np.stack([np.linspace(0, 2, 40), np.zeros(40), np.linspace(1, -1, 40)], axis=1)

    hold = attitude.paper_euler(gyr, 10.0, rates="hold")
    linear = attitude.paper_euler(gyr, 10.0, rates="linear")

    # Linear lags hold by half a sample of the ramp: ~0.05 s * 2 rad/s per s * 4 s of ramp.
    assert np.abs(wrap(hold - linear)).max() > 1e-2
    assert_allclose(wrap(linear - paper_rk4_np(gyr, 10.0, 0.1, "linear", (0, 0, 0))), 0.0, atol=1e-4)


def test_rate_table_roll_ramps_then_holds_like_the_papers_verification():
    # §V.1 (b): 50 deg/s about x for 38 s, then stopped; level, so (1.9) gives phi_dot = omega_x.
    t = np.arange(1, 501) * 0.1
    gyr = np.zeros((500, 3))
    gyr[t <= 38.0, 0] = np.radians(50.0)

    e = attitude.paper_euler(gyr, 10.0)

    expected_phi = np.radians(50.0) * np.minimum(t, 38.0)
    assert_allclose(wrap(e[:, 2] - expected_phi), 0.0, atol=2e-4)
    assert_allclose(e[:, :2], 0.0, atol=1e-6)


def test_pitch_through_90_deg_raises_at_the_first_singular_sample():
    gyr = np.tile([0.0, 1.0, 0.0], (30, 1))  # theta = (k + 1) * 0.1 rad after sample k

    with pytest.raises(SingularPitchError, match="first at sample 15") as info:
        attitude.estimate(gyr, None, 10.0, method="paper")  # 1.6 rad at sample 15 is past pi/2

    assert "\n" not in str(info.value)


def test_hold_mode_repeats_the_last_good_attitude_past_the_singularity():
    gyr = np.tile([0.0, 1.0, 0.0], (30, 1))

    e = attitude.paper_euler(gyr, 10.0, on_singular="hold")

    assert_allclose(e[14], [0.0, 1.5, 0.0], atol=1e-5)
    assert np.isfinite(e).all() and (e[15:] == e[14]).all()


@pytest.mark.parametrize("kwargs, message", [
    ({"method": "vqf"}, "valid methods: paper"),
    ({"step": 0.1}, "valid settings: step_s, rates, initial, on_singular"),
    ({"rates": "cubic"}, "rates must be one of hold, linear"),
    ({"step_s": 0.0}, "step_s"),
    ({"step_s": 11.0}, "step_s"),
    ({"step_s": 1e-6}, "RK4 steps per sample"),
    ({"initial": (0.0, np.pi / 2, 0.0)}, "initial"),
    ({"initial": (0.0, 0.0)}, "initial"),
    ({"on_singular": "ignore"}, "on_singular"),
])
def test_unknown_method_or_bad_setting_is_a_one_line_value_error(kwargs, message):
    with pytest.raises(ValueError, match=message) as info:
        attitude.estimate(np.zeros((5, 3)), None, 10.0, **{"method": "paper", **kwargs})
    assert "\n" not in str(info.value)


def test_methods_registry_lists_paper_with_its_settings():
    assert attitude.DEFAULT_METHOD in attitude.methods()
    assert attitude.methods()["paper"] is attitude.PaperSettings
    assert attitude.PaperSettings().step_s == 0.1 and attitude.PaperSettings().rates == "hold"
