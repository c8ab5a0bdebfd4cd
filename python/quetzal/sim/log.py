"""The log of a simulated run: numpy arrays with documented shapes and units, saved as .npz.

:data:`FIELDS` is the one list of the log's arrays (name, dtype, columns, unit,
meaning); docs/scenarios.md copies it. Row k is the state at firmware tick
k * (firmware rate / log rate): the plant before it steps on, the IMU sample
of that tick and the firmware's outputs for it.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Log", "FIELDS", "Field", "FLAG_NAMES", "true_attitude", "attitude_error", "quat_mul", "atomic_file",
           "temp_beside"]

FORMAT_VERSION = 2  # 2 added the supervisor's fields (sup_events, failsafe, refused_check, flight_mode)
# What a version-1 log reads as for the fields it lacks: nothing happened, OPEN_LOOP.
_V1_DEFAULTS = {"sup_events": 0, "failsafe": -1, "refused_check": -1, "flight_mode": 0}


@dataclass(frozen=True)
class Field:
    name: str
    dtype: str
    columns: tuple
    unit: str
    meaning: str


FIELDS = (
    Field("t", "f8", (), "s", "time of the firmware tick"),
    Field("pos", "f8", (3,), "m", "centre of mass, NED (z down: flying means z < 0)"),
    Field("vel", "f8", (3,), "m/s", "velocity of the centre of mass, NED"),
    Field("q", "f8", (4,), "1", "true attitude, body-to-NED quaternion [w, x, y, z]"),
    Field("omega", "f8", (3,), "rad/s", "true body rate, body FRD"),
    Field("q_est", "f8", (4,), "1", "firmware estimate, body-to-NED [w, x, y, z] (starts level, yaw 0)"),
    Field("euler_est", "f8", (3,), "rad", "firmware estimate, 3-2-1 angles [psi, theta, phi]"),
    Field("gyro_raw", "u2", (3,), "counts", "gyro ADC counts, x y z"),
    Field("acc_raw", "u2", (3,), "counts", "accelerometer ADC counts, x y z"),
    Field("gyro_rate", "f8", (3,), "rad/s", "the firmware's calibrated gyro rate (qz_gyro_convert of gyro_raw)"),
    Field("motor_w", "f8", (4,), "rad/s", "rotor speeds, rotors 1..4"),
    Field("esc_duty", "f8", (4,), "%", "PWM duty each ESC latched at its last frame"),
    Field("vbat", "f8", (), "V", "battery terminal voltage"),
    Field("ibat", "f8", (), "A", "battery current"),
    Field("soc", "f8", (), "1", "battery state of charge, 0..1"),
    Field("table_rate", "f8", (), "rad/s", "rate-table platform rate (0 on other mounts)"),
    Field("table_setpoint", "f8", (), "rad/s", "rate-table set-point from the profile"),
    Field("armed", "u1", (), "1", "firmware armed flag, 0 or 1"),
    Field("fw_flags", "u4", (), "bits", "QzVehicleFlags of the ticks since the previous row, OR-ed (FLAG_NAMES)"),
    Field("sup_events", "u4", (), "bits", "QzSupervisorEvent bits of the ticks since the previous row, OR-ed"),
    Field("failsafe", "i1", (), "1", "the last QzFailsafe that acted since the previous row (-1: none)"),
    Field("refused_check", "i1", (), "1", "the last QzArmCheck that refused an arm since the previous row (-1: none)"),
    Field("flight_mode", "u1", (), "1", "the QzFlightMode the tick flew (OPEN_LOOP when disarmed or refused)"),
)
ARRAYS = tuple(f.name for f in FIELDS)
# QzVehicleFlags, bit i -> name (firmware/include/quetzal/qz_vehicle.h; the tests compare).
FLAG_NAMES = ("gyro_saturated", "attitude_singular", "time_rejected", "arm_refused", "throttle_invalid",
              "mixer_limited")


@dataclass(frozen=True, eq=False)
class Log:
    """One run. Arrays are read-only; shapes (N,) or (N, columns) as in :data:`FIELDS`.

    Attributes beyond the arrays: ``scenario`` (its name), ``mount`` (its kind),
    ``scenario_text`` (the file's TOML), ``wall_s`` (wall-clock seconds of the C run).
    """

    scenario: str
    mount: str
    scenario_text: str
    wall_s: float
    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    q: np.ndarray
    omega: np.ndarray
    q_est: np.ndarray
    euler_est: np.ndarray
    gyro_raw: np.ndarray
    acc_raw: np.ndarray
    gyro_rate: np.ndarray
    motor_w: np.ndarray
    esc_duty: np.ndarray
    vbat: np.ndarray
    ibat: np.ndarray
    soc: np.ndarray
    table_rate: np.ndarray
    table_setpoint: np.ndarray
    armed: np.ndarray
    fw_flags: np.ndarray
    sup_events: np.ndarray
    failsafe: np.ndarray
    refused_check: np.ndarray
    flight_mode: np.ndarray

    def __post_init__(self):
        n = len(self.t)
        for f in FIELDS:
            arr = np.asarray(getattr(self, f.name), dtype=f.dtype)
            if arr.shape != (n, *f.columns):
                raise ValueError(f"log field {f.name} has shape {arr.shape}, expected {(n, *f.columns)}")
            arr = arr.copy() if arr is getattr(self, f.name) and arr.flags.writeable else arr
            arr.flags.writeable = False
            object.__setattr__(self, f.name, arr)

    def __len__(self) -> int:
        return len(self.t)

    def save(self, path) -> Path:
        """Writes a compressed .npz: every array, the metadata and a JSON ``units`` map.

        The file appears whole or not at all: it is written to a temporary file beside ``path`` and
        renamed over it, so an interrupted save (a signal, a full disk) leaves any previous file
        as it was and no partial one.

        Parameters
        ----------
        path : str or os.PathLike
            The file to write (by convention ending in .npz), replaced if it exists.

        Returns
        -------
        pathlib.Path
            ``path``.
        """
        path = Path(path)
        meta = {"scenario_name": np.array(self.scenario), "scenario_toml": np.array(self.scenario_text),
                "mount": np.array(self.mount), "wall_s": np.array(self.wall_s),
                "format_version": np.array(FORMAT_VERSION),
                "units": np.array(json.dumps({f.name: f.unit for f in FIELDS}))}
        with atomic_file(path) as fh:
            np.savez_compressed(fh, **{name: getattr(self, name) for name in ARRAYS}, **meta)
        return path

    @classmethod
    def load(cls, path) -> "Log":
        """Reads a file written by :meth:`save`; ValueError (one line) if it is not one.

        Parameters
        ----------
        path : str or os.PathLike
            A .npz log, of the current format or of format 1 (whose missing fields get defaults).

        Returns
        -------
        Log
            The run, its arrays read-only with the shapes of :data:`FIELDS`.

        Raises
        ------
        ValueError
            (one line) When the file cannot be read or is not a quetzal sim log.
        """
        try:
            with np.load(Path(path), allow_pickle=False) as data:
                v1 = "format_version" in data and int(data["format_version"]) == 1
                optional = _V1_DEFAULTS if v1 else {}
                missing = [k for k in (*ARRAYS, "scenario_name", "scenario_toml", "mount", "wall_s")
                           if k not in data and k not in optional]
                if missing:
                    raise ValueError(f"{path}: not a quetzal sim log (no {', '.join(missing)})")
                n = len(data["t"])
                arrays = {name: data[name] if name in data else np.full(n, optional[name]) for name in ARRAYS}
                meta = (str(data["scenario_name"]), str(data["mount"]), str(data["scenario_toml"]),
                        float(data["wall_s"]))
        except (OSError, EOFError) as exc:
            raise ValueError(f"{path}: cannot read the log: {getattr(exc, 'strerror', None) or exc}") from None
        except Exception as exc:  # zipfile and numpy raise several kinds for a damaged file
            if isinstance(exc, ValueError) and str(exc).startswith(f"{path}:"):
                raise
            raise ValueError(f"{path}: not a quetzal sim log ({type(exc).__name__})") from None
        return cls(*meta, **arrays)


def temp_beside(path) -> Path:
    """A new empty file beside ``path`` (same folder, so a rename onto ``path`` is atomic), with an
    ordinary file's mode (mkstemp's is private), for the caller to fill, rename and remove.

    Parameters
    ----------
    path : str or os.PathLike
        The file the temporary one will replace.

    Returns
    -------
    pathlib.Path
        The new empty file ``.<name>.<random>.tmp`` in ``path``'s folder, mode 0o666 less the umask.
    """
    path = Path(path)
    fd, temp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    mask = os.umask(0o022)
    os.umask(mask)
    os.chmod(temp, 0o666 & ~mask)
    return Path(temp)


@contextlib.contextmanager
def atomic_file(path):
    """A binary file object whose contents replace ``path`` only when the block completes; on any
    exception, KeyboardInterrupt included, the temporary file is removed and ``path`` is left as it
    was.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.

    Yields
    ------
    file object
        A binary file open for writing, on a temporary file beside ``path`` (see :func:`temp_beside`).
    """
    temp = temp_beside(path)
    try:
        with temp.open("wb") as fh:
            yield fh
        os.replace(temp, path)
    except BaseException:
        temp.unlink(missing_ok=True)
        raise


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of [w, x, y, z] quaternions (rows), b applied first.

    Parameters
    ----------
    a, b : array_like, shape (..., 4)
        Quaternions [w, x, y, z]; leading axes broadcast.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        The products a * b, float64 (not normalised).
    """
    aw, ax, ay, az = np.moveaxis(np.asarray(a, float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, float), -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def true_attitude(log: Log) -> np.ndarray:
    """The true attitude relative to the first row, conj(q0) * q, (N, 4).

    The firmware starts level at yaw 0 and integrates body rates only, so this is
    what its estimate should equal: on free, tether and gimbal mounts the plant
    starts level and this is q itself up to the start yaw; on the rate table it
    is the table's rotation about its axis.

    Parameters
    ----------
    log : Log
        A simulator log; ``log.q`` is the plant's body-to-world quaternion per row, shape (N, 4).

    Returns
    -------
    numpy.ndarray, shape (N, 4)
        conj(q[0]) * q per row, quaternions [w, x, y, z].
    """
    q0 = log.q[0] * np.array([1.0, -1.0, -1.0, -1.0])
    return quat_mul(np.broadcast_to(q0, log.q.shape), log.q)


def attitude_error(log: Log) -> np.ndarray:
    """Angle between the firmware estimate and :func:`true_attitude`, rad, (N,).

    Parameters
    ----------
    log : Log
        A simulator log with the true ``q`` and the firmware's estimate ``q_est``, each (N, 4).

    Returns
    -------
    numpy.ndarray, shape (N,)
        Rotation angle between the estimate and the true attitude, rad, in [0, pi].
    """
    q_true = true_attitude(log)
    dot = np.abs(np.sum(q_true * log.q_est, axis=1)) / (
        np.linalg.norm(q_true, axis=1) * np.linalg.norm(log.q_est, axis=1))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))
