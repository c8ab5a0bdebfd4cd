"""A rate-table log as arrays, and the constant-rate plateaus found in it.

A plateau is a stretch where the reference rate stays within a tolerance of its
first value for at least a minimum duration, on every axis; a settling margin is
dropped at each end, and the transitions between plateaus are ignored. Each
plateau is averaged (mean, standard deviation and standard error of the mean of
the readings).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["AXES", "GyroCalibrationError", "GyroRecord", "Plateau", "find_plateaus", "RAW_UNITS"]

AXES = "xyz"
RAW_UNITS = ("counts", "deg/s")
# An axis counts as the turning one when the others carry at most this fraction of its rate.
OFF_AXIS_FRACTION = 0.05


class GyroCalibrationError(ValueError):
    """Data that cannot be calibrated, or a bad setting: the message is one line naming the problem."""


def _frozen(arr, shape, name, source):
    arr = np.array(arr, dtype=float)
    if arr.shape != shape:
        raise GyroCalibrationError(f"{source}: {name} has shape {arr.shape}, expected {shape}")
    if not np.all(np.isfinite(arr)):
        k = int(np.flatnonzero(~np.isfinite(arr.reshape(len(arr), -1)).any(axis=1))[0])
        raise GyroCalibrationError(f"{source}: {name} is not finite at sample {k}")
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class GyroRecord:
    """One calibration log.

    ``t`` (N,) s, strictly increasing; ``ref_dps`` (N, 3) reference rate on the
    sensor axes, deg/s; ``raw`` (N, 3) readings in ``raw_unit``; optional
    ``temp_c`` (N,) deg C and ``force_mps2`` (N, 3) specific force on the sensor
    axes (at rest it points up); ``rails`` (low, high): readings at which the
    ADC saturates, when known; ``source`` names the log in messages.
    """

    t: np.ndarray
    ref_dps: np.ndarray
    raw: np.ndarray
    raw_unit: str
    temp_c: np.ndarray | None = None
    force_mps2: np.ndarray | None = None
    rails: tuple | None = None
    source: str = "log"

    def __post_init__(self):
        n = len(np.asarray(self.t))
        if n < 2:
            raise GyroCalibrationError(f"{self.source}: {n} samples; a log needs at least 2")
        put = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 - frozen dataclass
        put("t", _frozen(self.t, (n,), "t", self.source))
        put("ref_dps", _frozen(self.ref_dps, (n, 3), "the reference", self.source))
        put("raw", _frozen(self.raw, (n, 3), "the readings", self.source))
        if self.temp_c is not None:
            put("temp_c", _frozen(self.temp_c, (n,), "temp_c", self.source))
        if self.force_mps2 is not None:
            put("force_mps2", _frozen(self.force_mps2, (n, 3), "the specific force", self.source))
        if self.raw_unit not in RAW_UNITS:
            raise GyroCalibrationError(f"{self.source}: raw unit {self.raw_unit!r} is not one of "
                                       f"{', '.join(RAW_UNITS)}")
        bad = np.flatnonzero(np.diff(self.t) <= 0)
        if len(bad):
            k = int(bad[0]) + 1
            raise GyroCalibrationError(f"{self.source}: time is not increasing at sample {k} "
                                       f"(t = {self.t[k]:g} s after {self.t[k - 1]:g} s)")

    @property
    def sample_rate_hz(self) -> float:
        """1 / the median sample interval.

        Returns
        -------
        float
            1 / the median of ``diff(t)``, Hz (robust to the odd dropped or doubled sample).
        """
        return float(1.0 / np.median(np.diff(self.t)))


@dataclass(frozen=True, eq=False)
class Plateau:
    """One constant-rate stretch, averaged over its kept samples (the settling margins dropped).

    ``ref_dps`` (3,) mean reference, deg/s; ``raw_mean``/``raw_std``/``raw_sem`` (3,)
    in raw units (the standard error assumes independent samples); ``temp_c``
    (NaN without temperatures) and ``force_mps2`` (3,) or None are means too.
    ``kind`` is "rest", the turning axis "x"/"y"/"z", or "mixed" (several axes).
    """

    source: str
    t_start_s: float
    t_end_s: float
    samples: int
    kind: str
    ref_dps: np.ndarray
    raw_mean: np.ndarray
    raw_std: np.ndarray
    raw_sem: np.ndarray
    temp_c: float
    force_mps2: np.ndarray | None
    saturated: bool


def _first_exceed(ref: np.ndarray, start: int, stop: int, tol: float) -> int:
    """First index in (start, stop) where ref leaves tol of ref[start] on any axis, else stop."""
    i, block = start + 1, 256
    while i < stop:  # growing blocks: short segments cost little, long ones stay O(length)
        j = min(stop, i + block)
        out = np.abs(ref[i:j] - ref[start]).max(axis=1) > tol
        if out.any():
            return i + int(np.argmax(out))
        i, block = j, block * 2
    return stop


def _kind(ref: np.ndarray, tol: float) -> str:
    mag = np.abs(ref)
    if mag.max() <= tol:
        return "rest"
    i = int(np.argmax(mag))
    others = np.delete(mag, i)
    return AXES[i] if others.max() <= max(tol, OFF_AXIS_FRACTION * mag[i]) else "mixed"


def find_plateaus(record: GyroRecord, tolerance_dps: float = 0.2, min_duration_s: float = 2.0,
                  settle_s: float = 0.5) -> tuple[Plateau, ...]:
    """The plateaus of ``record``, in time order.

    A segment is a run of samples within ``tolerance_dps`` of its first sample on
    every axis, broken also at a gap longer than 5 median sample intervals; it is
    a plateau if it lasts at least ``min_duration_s``, and keeps the samples more
    than ``settle_s`` from either end (at least two).

    Parameters
    ----------
    record : GyroRecord
        One log.
    tolerance_dps : float
        How far the reference may move from a segment's first sample, deg/s.
    min_duration_s : float
        The shortest plateau, s.
    settle_s : float
        Samples dropped at each end, s.

    Returns
    -------
    tuple of Plateau
        In time order: each one's span (s), mean reference rate (3,) deg/s, mean reading (3,)
        in raw units and its scatter, kind ("rest", the turning axis, or "mixed") and saturation.
    """
    for name, value, low in (("tolerance", tolerance_dps, 0.0), ("minimum plateau duration", min_duration_s, 0.0),
                             ("settling margin", settle_s, -1e-300)):
        if not (math.isfinite(value) and value > low):
            raise GyroCalibrationError(f"the {name} must be a {'non-negative' if low < 0 else 'positive'} number, "
                                       f"got {value:g}")
    if min_duration_s <= 2 * settle_s:
        raise GyroCalibrationError(f"the minimum plateau duration ({min_duration_s:g} s) must exceed twice the "
                                   f"settling margin ({settle_s:g} s)")
    t, ref = record.t, record.ref_dps
    dt = np.diff(t)
    cuts = [0, *(np.flatnonzero(dt > 5 * np.median(dt)) + 1), len(t)]
    out = []
    for lo, hi in zip(cuts, cuts[1:]):
        s = lo
        while s < hi:
            e = _first_exceed(ref, s, hi, tolerance_dps)
            if t[e - 1] - t[s] >= min_duration_s:
                a = int(np.searchsorted(t, t[s] + settle_s, side="left"))
                b = int(np.searchsorted(t, t[e - 1] - settle_s, side="right"))
                if b - a >= 2:
                    out.append(_plateau(record, a, b, tolerance_dps))
            s = e
    return tuple(out)


def _plateau(rec: GyroRecord, a: int, b: int, tol: float) -> Plateau:
    raw = rec.raw[a:b]
    ref = rec.ref_dps[a:b].mean(axis=0)
    std = raw.std(axis=0, ddof=1)
    saturated = rec.rails is not None and bool(np.any((raw <= rec.rails[0]) | (raw >= rec.rails[1])))
    return Plateau(
        source=rec.source, t_start_s=float(rec.t[a]), t_end_s=float(rec.t[b - 1]), samples=b - a,
        kind=_kind(ref, tol), ref_dps=ref, raw_mean=raw.mean(axis=0), raw_std=std, raw_sem=std / math.sqrt(b - a),
        temp_c=float(rec.temp_c[a:b].mean()) if rec.temp_c is not None else float("nan"),
        force_mps2=rec.force_mps2[a:b].mean(axis=0) if rec.force_mps2 is not None else None, saturated=saturated)
