"""quetzal.kinematics against scipy's rotations and finite differences of 3-2-1 angles."""

import numpy as np
import pytest
from conftest import random_angles, rotation_error, scipy_rotation, wrap
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from quetzal import kinematics as kin

N = 4000
# float32 core: trig of angles up to pi carries a few 1e-7 of error.
ATOL = 3e-6


def test_dcm_is_transpose_of_scipy_body_to_world_matrix(rng):
    psi, theta, phi = random_angles(rng, N)

    c = kin.dcm(psi, theta, phi)

    expected = scipy_rotation(psi, theta, phi).as_matrix().transpose(0, 2, 1)
    assert c.shape == (N, 3, 3) and c.dtype == np.float64
    assert_allclose(c, expected, atol=ATOL)


def test_dcm_maps_world_vectors_to_body(rng):
    psi, theta, phi = random_angles(rng, 100)
    v_world = rng.normal(size=(100, 3))

    v_body = np.einsum("nij,nj->ni", kin.dcm(psi, theta, phi), v_world)

    assert_allclose(v_body, scipy_rotation(psi, theta, phi).inv().apply(v_world), atol=1e-5)


def test_euler_to_quat_matches_scipy_up_to_sign(rng):
    psi, theta, phi = random_angles(rng, N)

    q = kin.euler_to_quat(psi, theta, phi)

    ref = scipy_rotation(psi, theta, phi).as_quat()[:, [3, 0, 1, 2]]  # scalar-last -> [w,x,y,z]
    sign = np.sign(np.sum(q * ref, axis=1, keepdims=True))  # q and -q are the same rotation
    assert_allclose(q, sign * ref, atol=ATOL)
    assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-6)


def test_quat_to_euler_matches_scipy_as_euler(rng):
    rot = Rotation.random(N, random_state=rng)
    ref = rot.as_euler("ZYX")
    # Away from gimbal lock the angles are well conditioned; asin loses digits near +-90 deg.
    ok = np.abs(ref[:, 1]) < np.radians(80)

    angles = kin.quat_to_euler(rot.as_quat()[:, [3, 0, 1, 2]])

    assert angles.shape == (N, 3)
    assert_allclose(wrap(angles[ok] - ref[ok]), 0.0, atol=2e-5)
    # Everywhere, including near lock, the angles must describe the same rotation.
    assert rotation_error(kin.euler_to_quat(*angles.T), rot).max() < 1e-3


def test_quat_to_euler_ranges_sign_and_scale_invariance(rng):
    q = Rotation.random(500, random_state=rng).as_quat()[:, [3, 0, 1, 2]]

    a = kin.quat_to_euler(q)

    # Rescaling rounds differently in float32, which near gimbal lock moves the angles by ~1e-6.
    assert_allclose(wrap(kin.quat_to_euler(-q) - a), 0.0, atol=2e-5)
    assert_allclose(wrap(kin.quat_to_euler(3.5 * q) - a), 0.0, atol=2e-5)
    assert np.all(np.abs(a[:, [0, 2]]) <= np.pi + 1e-6) and np.all(np.abs(a[:, 1]) <= np.pi / 2 + 1e-6)


def test_euler_quat_round_trip(rng):
    psi, theta, phi = random_angles(rng, N)

    back = kin.quat_to_euler(kin.euler_to_quat(psi, theta, phi))

    assert_allclose(wrap(back[:, 0] - psi), 0.0, atol=5e-5)
    assert_allclose(back[:, 1], theta, atol=5e-5)
    assert_allclose(wrap(back[:, 2] - phi), 0.0, atol=5e-5)


@pytest.mark.parametrize("pitch", [np.pi / 2, -np.pi / 2])
def test_quat_to_euler_at_gimbal_lock_keeps_the_rotation(pitch):
    q = kin.euler_to_quat(0.7, pitch, -0.4)

    psi, theta, phi = kin.quat_to_euler(q)

    assert phi == 0.0 and theta == pytest.approx(pitch, abs=1e-6)
    assert rotation_error(kin.euler_to_quat(psi, theta, phi), scipy_rotation(0.7, pitch, -0.4)) < 1e-5


def test_body_rates_and_euler_rates_are_inverse(rng):
    psi, theta, phi = random_angles(rng, N, max_pitch=1.4)
    omega = rng.normal(size=(N, 3))

    rates = kin.euler_rates(psi, theta, phi, omega)

    assert_allclose(kin.body_rates(psi, theta, phi, rates), omega, atol=1e-4)
    assert_allclose(kin.euler_rates(psi, theta, phi, kin.body_rates(psi, theta, phi, omega)), omega, atol=1e-4)


def test_euler_rates_match_finite_difference_of_scipy_trajectory(rng):
    # Constant body rate: R(t) = R0 * exp(omega t); angles from scipy; central differences.
    t = np.linspace(0.0, 3.0, 301)
    dt = 1e-5
    for _ in range(10):
        r0 = Rotation.random(random_state=rng)
        omega = rng.normal(scale=1.0, size=3)
        ang = lambda tt: (r0 * Rotation.from_rotvec(np.outer(tt, omega))).as_euler("ZYX")  # noqa: E731, B023 (this draw's)
        a = ang(t)
        fd = wrap(ang(t + dt) - ang(t - dt)) / (2 * dt)
        ok = np.cos(a[:, 1]) > 0.1  # tan(theta) <= 10 keeps the float32 result well conditioned

        rates = kin.euler_rates(a[ok, 0], a[ok, 1], a[ok, 2], omega)

        assert_allclose(rates, fd[ok], rtol=1e-4, atol=1e-4)
        # (1.8) checked on its own: the finite-difference Euler rates give back the body rate.
        assert_allclose(kin.body_rates(a[ok, 0], a[ok, 1], a[ok, 2], fd[ok]), np.broadcast_to(omega, fd[ok].shape),
                        atol=1e-4)


def test_euler_rates_raise_at_singular_pitch_by_default():
    theta = np.zeros((2, 3))
    theta[1, 2] = np.pi / 2

    with pytest.raises(kin.SingularPitchError, match=r"1 of 6 inputs.*index \(1, 2\)") as info:
        kin.euler_rates(0.0, theta, 0.0, [0.1, 0.2, 0.3])

    assert isinstance(info.value, ValueError) and "\n" not in str(info.value)


def test_euler_rates_nan_mode_marks_only_singular_inputs_and_never_inf():
    # A sweep across +90 deg: either a finite value or NaN, never inf.
    theta = np.pi / 2 + np.linspace(-2e-3, 2e-3, 4001)

    rates = kin.euler_rates(0.3, theta, -0.2, [0.5, 1.0, -1.5], on_singular="nan")

    cos = np.abs(np.cos(theta))
    clear = np.abs(cos - 1e-3) > 1e-6  # the header's threshold; skip points an ulp from it
    assert not np.isinf(rates).any()
    assert np.isnan(rates[clear & (cos < 1e-3)]).all()
    assert np.isfinite(rates[clear & (cos > 1e-3)]).all()
    assert 0 < np.count_nonzero(cos < 1e-3) < len(theta)


def test_euler_rates_nan_input_gives_nan_not_singular_error():
    rates = kin.euler_rates(0.0, [0.1, np.nan], 0.0, [1.0, 0.0, 0.0])

    assert np.isfinite(rates[0]).all() and np.isnan(rates[1]).all()


def test_angles_broadcast_against_vector_leading_axes(rng):
    omega = rng.normal(size=(4, 5, 3))

    rates = kin.euler_rates(0.1, np.linspace(-1, 1, 5), 0.2, omega)

    assert rates.shape == (4, 5, 3)
    assert_allclose(rates[2, 3], kin.euler_rates(0.1, 0.5, 0.2, omega[2, 3]), atol=0)
    assert kin.dcm(0.1, 0.2, 0.3).shape == (3, 3) and kin.euler_to_quat(0, 0, [0, 1]).shape == (2, 4)


@pytest.mark.parametrize("call", [
    lambda: kin.dcm([0.1, 0.2], [0.1, 0.2, 0.3], 0.0),
    lambda: kin.euler_rates(0.0, 0.0, 0.0, [1.0, 2.0]),
    lambda: kin.euler_rates(np.zeros(3), 0.0, 0.0, np.zeros((4, 3))),
    lambda: kin.body_rates("a", 0.0, 0.0, [1, 2, 3]),
    lambda: kin.euler_to_quat([[0.1], [0.1, 0.2]], 0, 0),
    lambda: kin.quat_to_euler([1.0, 0.0, 0.0]),
    lambda: kin.quat_to_euler([0.0, 0.0, 0.0, 0.0]),
    lambda: kin.euler_rates(0.0, 0.0, 0.0, [1, 2, 3], on_singular="ignore"),
    lambda: kin.dcm(1j, 0, 0),
])
def test_bad_input_raises_one_line_value_error(call):
    with pytest.raises(ValueError) as info:
        call()
    assert "\n" not in str(info.value) and not isinstance(info.value, kin.SingularPitchError)
