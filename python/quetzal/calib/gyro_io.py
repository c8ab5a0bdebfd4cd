"""Gyro calibration files: the CSV and simulator logs in, the calibration JSON out.

The CSV format (docs/calibration.md): a header naming the columns, then one
row per sample. Required: ``t`` (s), ``ref_x, ref_y, ref_z`` (reference rate on
the sensor axes, deg/s), ``raw_x, raw_y, raw_z`` (readings in the sensor's own
unit). Optional: ``temp_c`` (deg C) and ``acc_x, acc_y, acc_z`` (specific force
on the sensor axes, m/s^2, for the g-sensitivity). Other columns are ignored;
lines starting with ``#`` are comments. A simulator ``log.npz`` of a rate-table
run is read too (the reference is the table rate on the table axis).
"""

from __future__ import annotations

import datetime

import numpy as np

from quetzal.calib.gyro import GyroCalibration
from quetzal.calib.gyro_plateaus import GyroCalibrationError, GyroRecord
from quetzal.calib.log_files import is_sim_log, load_sim_log, raw_unit, read_table
from quetzal.calib.log_files import write_json as _write_json
from quetzal.report import jsonable

__all__ = ["read_log", "read_csv", "read_sim_log", "calibration_document", "write_json", "FORMAT_VERSION",
           "REQUIRED_COLUMNS"]

FORMAT_VERSION = 1
REQUIRED_COLUMNS = ("t", "ref_x", "ref_y", "ref_z", "raw_x", "raw_y", "raw_z")
ACC_COLUMNS = ("acc_x", "acc_y", "acc_z")
STANDARD_GRAVITY = 9.80665


def read_log(path, raw_unit: str = "auto") -> GyroRecord:
    """A CSV or a simulator .npz (by its zip signature), as a :class:`GyroRecord`.

    Parameters
    ----------
    path : str or pathlib.Path
        A CSV (:func:`read_csv`) or a simulator log.npz of a rate-table run (:func:`read_sim_log`).
    raw_unit : {"auto", "counts", "deg/s"}
        "auto": CSV whole-number readings are counts, others deg/s; .npz: counts.

    Returns
    -------
    GyroRecord
        The log, ``t`` (N,) s, ``ref_dps`` and ``raw`` (N, 3).

    Raises
    ------
    GyroCalibrationError
        (one line) For a file that cannot be read as either.
    """
    if is_sim_log(path, raw_unit, error=GyroCalibrationError):
        return read_sim_log(path)
    return read_csv(path, raw_unit)


def read_csv(path, raw_unit: str = "auto") -> GyroRecord:
    """Reads the CSV format of the module docstring.

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV: t (s), ref_x..z (deg/s), raw_x..z, optional temp_c and acc_x..z.
    raw_unit : {"auto", "counts", "deg/s"}
        The readings' unit; "auto": whole numbers are counts, others deg/s.

    Returns
    -------
    GyroRecord
        The log, ``t`` (N,) s, ``ref_dps`` and ``raw`` (N, 3).

    Raises
    ------
    GyroCalibrationError
        (one line) On any problem: a missing column, a bad cell, times not increasing.
    """
    col, _rows = read_table(path, REQUIRED_COLUMNS, groups=(ACC_COLUMNS,), optional=("temp_c",),
                            error=GyroCalibrationError)
    raw = np.stack([col[f"raw_{a}"] for a in "xyz"], axis=1)
    return GyroRecord(
        t=col["t"], ref_dps=np.stack([col[f"ref_{a}"] for a in "xyz"], axis=1), raw=raw,
        raw_unit=_raw_unit(path, raw, raw_unit), temp_c=col.get("temp_c"),
        force_mps2=np.stack([col[c] for c in ACC_COLUMNS], axis=1) if ACC_COLUMNS[0] in col else None,
        source=str(path))


def _raw_unit(path, raw: np.ndarray, asked: str) -> str:
    return raw_unit(path, raw, asked, "deg/s", "raw", error=GyroCalibrationError)


def read_sim_log(path) -> GyroRecord:
    """A simulator log.npz of a rate-table run: reference = table rate on the table axis, raw = gyro counts.

    The specific force is gravity along the table axis (held vertical, pointing
    up), and the temperature follows the scenario's ``temperature_c`` and its
    ``temperature`` commands; the rails are 0 and the ADC's full scale.

    Parameters
    ----------
    path : str or pathlib.Path
        The log.npz that ``quetzal sim`` wrote for a rate-table scenario.

    Returns
    -------
    GyroRecord
        ``t`` (N,) s, ``ref_dps`` (N, 3) deg/s, ``raw`` (N, 3) counts, ``temp_c`` (N,) deg C,
        ``force_mps2`` (N, 3) m/s^2.

    Raises
    ------
    GyroCalibrationError
        (one line) For a log that is not of a rate-table run, or cannot be read.
    """
    log, sc = load_sim_log(path, error=GyroCalibrationError)
    if log.mount != "rate_table":
        raise GyroCalibrationError(f"{path}: a simulator log of the {log.mount!r} mount has no reference rate "
                                   "(calibration needs mount kind = 'rate_table')")
    axis = np.asarray(sc.mount.params.get("table_axis_body", (1.0, 0.0, 0.0)), float)
    axis = axis / np.linalg.norm(axis)
    temp = np.full(len(log.t), float(sc.sensors.imu.get("temperature_c", 25.0)))
    for cmd in sc.script:
        if cmd.cmd == "temperature":
            temp[log.t >= cmd.t_s - 1e-9] = cmd.value[0]
    gravity = float(sc.airframe.get("gravity_mps2", STANDARD_GRAVITY))
    return GyroRecord(
        t=log.t, ref_dps=np.degrees(log.table_rate)[:, None] * axis, raw=log.gyro_raw.astype(float),
        raw_unit="counts", temp_c=temp, force_mps2=np.broadcast_to(gravity * axis, (len(log.t), 3)),
        rails=(0.0, float(sc.sensors.gyro.get("adc_full_scale", 1023))), source=str(path))


def calibration_document(cal: GyroCalibration, records, *, sensor_id: str = "", settings: dict | None = None,
                         date: str | None = None) -> dict:
    """The calibration as the JSON document of docs/calibration.md (NaN as null).

    Parameters
    ----------
    cal : GyroCalibration
        The fit.
    records : sequence of GyroRecord
        The logs it was fitted to (their sources and sizes go into the document).
    sensor_id : str
        The sensor's identifier, stored as given.
    settings : dict, optional
        The plateau and model settings used, stored as given.
    date : str, optional
        ISO date of the calibration; None: today.

    Returns
    -------
    dict
        JSON-ready: plain floats (10 significant digits), lists and None for NaN.
    """
    lines = [{"axis": ln.axis, "m": ln.m, "b": ln.b, "m_se": ln.m_se, "b_se": ln.b_se, "gain": ln.gain,
              "points": len(ln.rates_dps), "residual_rms": ln.residual_rms} for ln in cal.lines]
    plateaus = [{"source": p.source, "t_start_s": p.t_start_s, "t_end_s": p.t_end_s, "samples": p.samples,
                 "kind": p.kind, "ref_dps": p.ref_dps, "raw_mean": p.raw_mean, "raw_sem": p.raw_sem,
                 "raw_std": p.raw_std, "temp_c": p.temp_c, "saturated": p.saturated, "used": bool(u),
                 "residual_dps": r} for p, u, r in zip(cal.plateaus, cal.used, cal.residuals_dps)]
    rates = [r.sample_rate_hz for r in records]
    doc = {
        "format_version": FORMAT_VERSION, "kind": "gyro_calibration", "model": cal.model, "raw_unit": cal.raw_unit,
        "calibrated_axes": cal.axes, "bias": cal.bias, "bias_se": cal.bias_se, "matrix": cal.matrix,
        "matrix_se": cal.matrix_se, "sensitivity": cal.sensitivity, "sensitivity_se": cal.sensitivity_se,
        "paper_fit": lines or None,
        "g_sensitivity": None if cal.g_sensitivity is None else
        {"matrix": cal.g_sensitivity, "se": cal.g_sensitivity_se},
        "temperature": {"degree": cal.temp_degree, "ref_c": cal.temp_ref_c, "coeffs": cal.temp_coeffs,
                        "coeffs_se": cal.temp_coeffs_se},
        "residual_rms_dps": cal.residual_rms_dps, "residual_max_dps": cal.residual_max_dps,
        "residual_rms_ppm_fs": cal.residual_rms_ppm_fs, "full_scale_dps": cal.full_scale_dps,
        "sensor_id": sensor_id, "date": date or datetime.date.today().isoformat(),
        "sample_rate_hz": float(np.median(rates)),
        "sources": [{"path": r.source, "samples": len(r.t), "duration_s": float(r.t[-1] - r.t[0]),
                     "sample_rate_hz": r.sample_rate_hz} for r in records],
        "settings": settings or {}, "plateaus": plateaus, "notes": list(cal.notes),
        "units": {"bias": cal.raw_unit, "matrix": f"rad/s per {cal.raw_unit}",
                  "sensitivity": f"{cal.raw_unit} per deg/s", "g_sensitivity": f"{cal.raw_unit} per m/s^2",
                  "temperature.coeffs": f"{cal.raw_unit} per degC^k, k = 1..degree, about ref_c",
                  "omega": "rad/s = matrix @ (raw - bias - g_sensitivity @ f - temperature terms)"},
    }
    return jsonable(doc, digits=10)


def write_json(path, doc: dict) -> None:
    """Writes ``doc`` to ``path``; GyroCalibrationError (one line) if it cannot.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    doc : dict
        A JSON-ready document.
    """
    _write_json(path, doc, error=GyroCalibrationError)
