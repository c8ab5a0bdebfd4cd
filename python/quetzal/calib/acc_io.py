"""Accelerometer calibration files: CSV and simulator logs in, the calibration JSON out.

CSV (docs/calibration.md): a header naming the columns, one row per sample. Required: ``t`` (s),
``acc_x, acc_y, acc_z`` (readings: whole numbers are ADC counts, others m/s^2, as the gyro's
CSV). Optional: ``gyro_x, gyro_y, gyro_z`` (any unit; whole numbers are counts), which
sharpen the stillness test. ``#`` lines are comments. A simulator ``log.npz`` is read as
``acc_raw`` counts (and ``gyro_raw``); on a rate-table mount the table axis, held vertical,
gives each window a reference specific force of g along it.
"""

from __future__ import annotations

import datetime

import numpy as np

from quetzal.calib.acc import AccCalibration
from quetzal.calib.acc_windows import AccCalibrationError, AccRecord
from quetzal.calib.log_files import is_sim_log, load_sim_log, raw_unit, read_table
from quetzal.calib.log_files import write_json as _write_json
from quetzal.report import jsonable

__all__ = ["read_log", "read_csv", "read_sim_log", "calibration_document", "write_json", "FORMAT_VERSION",
           "REQUIRED_COLUMNS"]

FORMAT_VERSION = 1
REQUIRED_COLUMNS = ("t", "acc_x", "acc_y", "acc_z")
GYRO_COLUMNS = ("gyro_x", "gyro_y", "gyro_z")
STANDARD_GRAVITY = 9.80665


def read_log(path, raw_unit: str = "auto") -> AccRecord:
    """A CSV or a simulator .npz (by its zip signature); ``raw_unit`` "auto", "counts" or "m/s^2".

    Parameters
    ----------
    path : str or os.PathLike
        A CSV (columns t, ax, ay, az, optionally gx, gy, gz) or a simulator log.npz.
    raw_unit : {"auto", "counts", "m/s^2"}, optional
        The CSV readings' unit; "auto" tells integers (counts) from the rest.

    Returns
    -------
    AccRecord
        Time (N,) s, readings (N, 3) and, when present, gyro readings (N, 3).
    """
    if is_sim_log(path, raw_unit, error=AccCalibrationError):
        return read_sim_log(path)
    return read_csv(path, raw_unit)


def read_csv(path, raw_unit: str = "auto") -> AccRecord:
    """An accelerometer CSV (t in s, ax, ay, az and optionally gx, gy, gz) as an :class:`AccRecord`.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file.
    raw_unit : {"auto", "counts", "m/s^2"}, optional
        The readings' unit; "auto" tells integers (counts) from the rest.

    Returns
    -------
    AccRecord
        Time (N,) s, readings (N, 3) in ``raw_unit``, gyro (N, 3) in counts or deg/s if given.

    Raises
    ------
    AccCalibrationError
        When the file cannot be read or lacks a column.
    """
    col, _rows = read_table(path, REQUIRED_COLUMNS, groups=(GYRO_COLUMNS,), error=AccCalibrationError)
    acc = np.stack([col[c] for c in REQUIRED_COLUMNS[1:]], axis=1)
    unit = _raw_unit(path, acc, raw_unit)
    g = np.stack([col[c] for c in GYRO_COLUMNS], axis=1) if GYRO_COLUMNS[0] in col else None
    g_unit = "counts" if g is not None and np.all(g == np.round(g)) else "deg/s"
    return AccRecord(t=col["t"], acc=acc, raw_unit=unit, gyro=g, gyro_unit=g_unit, source=str(path))


def _raw_unit(path, raw, asked: str) -> str:
    return raw_unit(path, raw, asked, "m/s^2", "acc", error=AccCalibrationError)


def read_sim_log(path) -> AccRecord:
    """A simulator log.npz: acc_raw and gyro_raw counts; a rate table's axis gives the reference.

    Parameters
    ----------
    path : str or os.PathLike
        A simulator log.npz.

    Returns
    -------
    AccRecord
        See :func:`record_from_sim`.
    """
    log, sc = load_sim_log(path, error=AccCalibrationError)
    return record_from_sim(log, sc, str(path))


def record_from_sim(log, sc, source: str) -> AccRecord:
    """The :class:`AccRecord` of a simulator log and its parsed scenario (no npz round trip).

    Parameters
    ----------
    log : Log
        The simulator log: ``t`` (N,) s, ``acc_raw`` and ``gyro_raw`` (N, 3) counts.
    sc : Scenario
        Its scenario: gravity (m/s^2) and, on a rate table, the table's axis in body axes.
    source : str
        Where the log came from, recorded in the result.

    Returns
    -------
    AccRecord
        Readings in counts; on a rate table the reference specific force (N, 3), m/s^2.
    """
    gravity = float(sc.airframe.get("gravity_mps2", STANDARD_GRAVITY))
    ref = None
    if log.mount == "rate_table":
        axis = np.asarray(sc.mount.params.get("table_axis_body", (1.0, 0.0, 0.0)), float)
        ref = np.broadcast_to(gravity * axis / np.linalg.norm(axis), (len(log.t), 3))
    return AccRecord(t=log.t, acc=log.acc_raw.astype(float), raw_unit="counts", gyro=log.gyro_raw.astype(float),
                     gyro_unit="counts", ref_mps2=ref, gravity_mps2=gravity, source=source)


def calibration_document(cal: AccCalibration, records, *, sensor_id: str = "", settings: dict | None = None,
                         date: str | None = None) -> dict:
    """The calibration as the JSON document of docs/calibration.md (NaN as null).

    Parameters
    ----------
    cal : AccCalibration
        The calibration.
    records : iterable of AccRecord
        The logs it was fitted to, listed as its sources.
    sensor_id : str, optional
        The sensor's name or serial number.
    settings : dict or None, optional
        The options of the fit, recorded as given.
    date : str or None, optional
        ISO date; today when None.

    Returns
    -------
    dict
        JSON-ready document (kind "acc_calibration"): bias in raw units, matrix in m/s^2 per raw unit,
        residuals in m/s^2.
    """
    windows = [{"source": w.source, "t_start_s": w.t_start_s, "t_end_s": w.t_end_s, "samples": w.samples,
                "raw_mean": w.raw_mean, "raw_std": w.raw_std, "raw_sem": w.raw_sem, "ref_mps2": w.ref_mps2,
                "residual_mps2": r} for w, r in zip(cal.windows, cal.residuals_mps2)]
    doc = {
        "format_version": FORMAT_VERSION, "kind": "acc_calibration", "sensor": "accelerometer", "model": cal.model,
        "parameters": cal.parameters, "referenced": cal.referenced, "raw_unit": cal.raw_unit,
        "bias": cal.bias, "bias_se": cal.bias_se, "matrix": cal.matrix, "matrix_se": cal.matrix_se,
        "sensitivity": np.linalg.inv(cal.matrix), "gravity_mps2": cal.gravity_mps2,
        "orientations": cal.orientations, "residual_rms_mps2": cal.residual_rms_mps2,
        "residual_max_mps2": cal.residual_max_mps2, "sensor_id": sensor_id,
        "date": date or datetime.date.today().isoformat(),
        "sources": [{"path": r.source, "samples": len(r.t), "duration_s": float(r.t[-1] - r.t[0]),
                     "sample_rate_hz": r.sample_rate_hz} for r in records],
        "settings": settings or {}, "windows": windows, "notes": list(cal.notes),
        "units": {"bias": cal.raw_unit, "matrix": f"m/s^2 per {cal.raw_unit}",
                  "sensitivity": f"{cal.raw_unit} per m/s^2", "f": "m/s^2 = matrix @ (raw - bias)"},
    }
    return jsonable(doc, digits=10)


def write_json(path, doc: dict) -> None:
    """Writes ``doc`` to ``path``; AccCalibrationError (one line) if it cannot.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    doc : dict
        A JSON-ready document.
    """
    _write_json(path, doc, error=AccCalibrationError)
