"""3-2-1 Euler kinematics of the paper (§III), vectorised over numpy arrays.

Every function is one call of a batch function of the C core (qz_batch.h),
so the numbers are the ones the firmware computes, in float32; results are
returned as float64 arrays. Angle arguments broadcast against each other and
against the leading axes of vector arguments. Conventions:

* angles in rad: yaw ``psi`` (about world down), pitch ``theta``, roll ``phi``;
* body rates ``omega`` = (omega_x, omega_y, omega_z) in rad/s, body FRD axes;
* Euler rates ordered [psi_dot, theta_dot, phi_dot], rad/s;
* quaternions Hamilton [w, x, y, z], body-to-world (world NED).

The paper prints (1.5) with phi and psi exchanged; :func:`dcm` is the
corrected product Rphi*Rtheta*Rpsi. (1.8) and (1.9) are implemented as printed.
"""

from __future__ import annotations

import numpy as np

from quetzal.core import as_c_array, empty_rows, float32_rows, lib

__all__ = ["SingularPitchError", "dcm", "euler_rates", "body_rates", "euler_to_quat", "quat_to_euler"]

_ON_SINGULAR = ("raise", "nan")


class SingularPitchError(ValueError):
    """(1.9) was asked for at |pitch| within ~0.057 deg of 90 deg, where it has no value."""


def _real(values, name: str) -> np.ndarray:
    try:
        arr = np.asarray(values)
    except (ValueError, TypeError):
        raise ValueError(f"{name} must be a regular numeric array, got a ragged sequence") from None
    if arr.dtype.kind not in "iuf":
        got = arr.dtype if arr.dtype.kind != "O" else type(values).__name__
        raise ValueError(f"{name} must be real numbers, got {got}")
    return arr


def _vectors(values, width: int, name: str) -> np.ndarray:
    arr = _real(values, name)
    if arr.ndim == 0 or arr.shape[-1] != width:
        raise ValueError(f"{name} must have shape (..., {width}), got {arr.shape}")
    return arr


def _broadcast(named_shapes: dict[str, tuple]) -> tuple:
    try:
        return np.broadcast_shapes(*named_shapes.values())
    except ValueError:
        listed = ", ".join(f"{k} {v}" for k, v in named_shapes.items())
        raise ValueError(f"leading shapes do not broadcast: {listed}") from None


def _euler_rows(psi, theta, phi, shape: tuple) -> np.ndarray:
    """(N, 3) float32 rows laid out as QzEuler {psi, theta, phi}."""
    e = np.empty((*shape, 3), dtype=np.float32)
    e[..., 0], e[..., 1], e[..., 2] = psi, theta, phi
    return e.reshape(-1, 3)


def _angles(psi, theta, phi, **vectors: np.ndarray):
    """Validates and broadcasts angles with the leading axes of ``vectors``."""
    psi, theta, phi = _real(psi, "psi"), _real(theta, "theta"), _real(phi, "phi")
    shapes = {"psi": psi.shape, "theta": theta.shape, "phi": phi.shape}
    shapes.update({name: v.shape[:-1] for name, v in vectors.items()})
    shape = _broadcast(shapes)
    return shape, _euler_rows(psi, theta, phi, shape)


def _vector_rows(v: np.ndarray, shape: tuple) -> np.ndarray:
    return float32_rows(np.broadcast_to(v, (*shape, v.shape[-1])), v.shape[-1], "vector")


def dcm(psi, theta, phi) -> np.ndarray:
    """World-to-body direction cosine matrix of (1.5), corrected.

    Parameters
    ----------
    psi, theta, phi : array_like
        Yaw, pitch, roll in rad; broadcast together to shape (...).

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)
        C with v_body = C @ v_world; the transpose of the body-to-world matrix.
    """
    shape, e = _angles(psi, theta, phi)
    out = empty_rows(len(e), 3, 3)
    lib.qz_batch_euler_dcm(as_c_array(e, "QzEuler"), len(e), as_c_array(out, "QzMat3"))
    return out.reshape(*shape, 3, 3).astype(np.float64)


def euler_rates(psi, theta, phi, omega, on_singular: str = "raise") -> np.ndarray:
    """Euler rates from body rates by (1.9).

    Parameters
    ----------
    psi, theta, phi : array_like
        Yaw, pitch, roll in rad.
    omega : array_like, shape (..., 3)
        Body rates (omega_x, omega_y, omega_z), rad/s.
    on_singular : {"raise", "nan"}
        At |pitch| within ~0.057 deg of 90 deg (1.9) has no value:
        ``"raise"`` raises :class:`SingularPitchError`, ``"nan"`` returns NaN rows there.
        (A NaN input gives a NaN row in either mode; it is not the singularity.)

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        [psi_dot, theta_dot, phi_dot], rad/s, over the broadcast leading shape.

    Raises
    ------
    SingularPitchError
        With ``on_singular="raise"``, when any input is at the singularity.
    """
    if on_singular not in _ON_SINGULAR:
        raise ValueError(f"on_singular must be one of {', '.join(_ON_SINGULAR)}; got {on_singular!r}")
    omega = _vectors(omega, 3, "omega")
    shape, e = _angles(psi, theta, phi, omega=omega)
    w = _vector_rows(omega, shape)
    out = empty_rows(len(e), 3)
    failed = lib.qz_batch_euler_rates(as_c_array(e, "QzEuler"), as_c_array(w, "QzVec3"), len(e),
                                      as_c_array(out, "QzVec3"))
    if failed and on_singular == "raise":
        # Rows that are NaN only because an input was NaN are not the singularity.
        singular = np.isnan(out).any(axis=1) & np.isfinite(e).all(axis=1) & np.isfinite(w).all(axis=1)
        if singular.any():
            first = int(np.argmax(singular))
            index = np.unravel_index(first, shape) if shape else ()
            raise SingularPitchError(
                f"euler_rates: {int(singular.sum())} of {len(e)} inputs are at the pitch singularity "
                f"(|theta| ~ 90 deg), first at index {tuple(int(i) for i in index)} with "
                f"theta = {float(e[first, 1]):.6g} rad; pass on_singular='nan' to get NaN there")
    return out.reshape(*shape, 3).astype(np.float64)


def body_rates(psi, theta, phi, euler_rates) -> np.ndarray:
    """Body rates from Euler rates by (1.8); defined at every attitude.

    Parameters
    ----------
    psi, theta, phi : array_like
        Yaw, pitch, roll in rad.
    euler_rates : array_like, shape (..., 3)
        [psi_dot, theta_dot, phi_dot], rad/s.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        omega = (omega_x, omega_y, omega_z), rad/s, body axes.
    """
    rates = _vectors(euler_rates, 3, "euler_rates")
    shape, e = _angles(psi, theta, phi, euler_rates=rates)
    r = _vector_rows(rates, shape)
    out = empty_rows(len(e), 3)
    lib.qz_batch_body_rates(as_c_array(e, "QzEuler"), as_c_array(r, "QzVec3"), len(e),
                            as_c_array(out, "QzVec3"))
    return out.reshape(*shape, 3).astype(np.float64)


def euler_to_quat(psi, theta, phi) -> np.ndarray:
    """Body-to-world quaternion q = qz(psi) * qy(theta) * qx(phi).

    Parameters
    ----------
    psi, theta, phi : array_like
        Yaw, pitch, roll in rad.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        Unit quaternions [w, x, y, z].
    """
    shape, e = _angles(psi, theta, phi)
    out = empty_rows(len(e), 4)
    lib.qz_batch_euler_to_quat(as_c_array(e, "QzEuler"), len(e), as_c_array(out, "QzQuat"))
    return out.reshape(*shape, 4).astype(np.float64)


def quat_to_euler(q) -> np.ndarray:
    """3-2-1 angles of body-to-world quaternions.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions [w, x, y, z], normalised here; q and -q give the same angles.
        A non-finite quaternion gives a NaN row.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        [psi, theta, phi] in rad: psi, phi in (-pi, pi], theta in [-pi/2, pi/2].
        At gimbal lock (theta = +-pi/2) phi is 0 and psi holds the whole yaw.

    Raises
    ------
    ValueError
        For a zero quaternion, which is no rotation.
    """
    q = _vectors(q, 4, "q")
    shape = q.shape[:-1]
    rows = float32_rows(q, 4, "q")
    zero = ~np.any(rows, axis=1)
    if zero.any():
        first = np.unravel_index(int(np.argmax(zero)), shape) if shape else ()
        raise ValueError(f"quat_to_euler: q has zero norm at index {tuple(int(i) for i in first)}")
    out = empty_rows(len(rows), 3)
    # The core returns NaN angles for a non-finite quaternion.
    lib.qz_batch_quat_to_euler(as_c_array(rows, "QzQuat"), len(rows), as_c_array(out, "QzEuler"))
    return out.reshape(*shape, 3).astype(np.float64)
