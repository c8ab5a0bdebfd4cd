"""Shared fixtures: seeded randomness, 3-2-1 angle helpers for the reference checks, and the ARM
flight image under QEMU."""

import os

import numpy as np
import pytest
from scipy.spatial.transform import Rotation


@pytest.fixture
def rng():
    """A fresh generator per test, so each test's draws do not depend on test order."""
    return np.random.default_rng(20240611)


def random_angles(rng, n, max_pitch=1.5):
    """n random (psi, theta, phi) in rad, pitch kept away from the singularity."""
    psi = rng.uniform(-np.pi, np.pi, n)
    theta = rng.uniform(-max_pitch, max_pitch, n)
    phi = rng.uniform(-np.pi, np.pi, n)
    return psi, theta, phi


def scipy_rotation(psi, theta, phi):
    """Body-to-world rotation of 3-2-1 angles, by scipy (intrinsic z-y'-x'')."""
    return Rotation.from_euler("ZYX", np.stack(np.broadcast_arrays(psi, theta, phi), axis=-1))


def wrap(angle):
    """Angle differences wrapped to [-pi, pi), for comparing angles near +-pi."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def rotation_error(q_wxyz, rotation):
    """Angle (rad) of the rotation between quaternions [w, x, y, z] and a scipy Rotation."""
    q = np.asarray(q_wxyz)
    return (Rotation.from_quat(q[..., [1, 2, 3, 0]]).inv() * rotation).magnitude()


@pytest.fixture(scope="session")
def flight_image():
    """The ARM flight image (quetzal.hil.board.default_image: QZ_ARM_BUILD, default build/arm).
    Skipped without it or without qemu-system-arm, unless QZ_REQUIRE_ARM=1 (make test), which
    makes that a failure, so that CI cannot pass a broken ARM build unnoticed."""
    from quetzal.hil import board

    image = board.default_image().resolve()
    reason = board.missing(image)
    if reason is not None:
        if os.environ.get("QZ_REQUIRE_ARM") == "1":
            pytest.fail(f"QZ_REQUIRE_ARM=1 but {reason}")
        pytest.skip(reason)
    return image
