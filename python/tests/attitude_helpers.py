"""Synthetic IMU logs and BROAD's error metrics shared by the attitude estimator tests (test_attitude_quetzal*.py).

The truths are scipy Rotations; the estimator never makes its own reference.
"""

import numpy as np
from scipy.spatial.transform import Rotation

G = 9.81
UP_NED = np.array([0.0, 0.0, -G])  # specific force at rest, NED: it points up


def errors_deg(q_wxyz, truth):
    """Inclination and heading errors (deg) of q_err = q_est * q_ref^-1 in the earth frame (BROAD's metrics)."""
    x, y, z, w = (Rotation.from_quat(np.asarray(q_wxyz)[:, [1, 2, 3, 0]]) * truth.inv()).as_quat().T
    inclination = 2 * np.arccos(np.clip(np.sqrt(w * w + z * z), 0.0, 1.0))
    heading = (2 * np.arctan2(z, w) + np.pi) % (2 * np.pi) - np.pi
    return np.degrees(inclination), np.degrees(heading)


def static_log(attitude_rot, n, rng=None, gyr_noise=0.0, acc_noise=0.0):
    """n samples at rest in attitude_rot (body to NED): gyro and specific force, plus white noise from rng."""
    gyr = np.zeros((n, 3)) + (rng.normal(0.0, gyr_noise, (n, 3)) if rng is not None else 0.0)
    acc = (np.tile(attitude_rot.inv().apply(UP_NED), (n, 1))
           + (rng.normal(0.0, acc_noise, (n, 3)) if rng is not None else 0.0))
    return gyr, acc
