"""Reading a still IMU log for ``quetzal noise``: a CSV or a simulator log.npz as :class:`Channels`,
every gyro and accelerometer axis in SI (rad/s, m/s^2). The file formats are in docs/calibration.md.
numpy loads inside the functions, so that ``quetzal --help`` stays instant.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

__all__ = ["Channels", "LogError", "load_log"]

AXES = ("x", "y", "z")
# Column-name suffix -> (unit, SI per unit). A bare name takes its unit from --unit (gyros) or is m/s^2.
GYRO_SUFFIXES = {"_rad_s": ("rad/s", 1.0), "_dps": ("deg/s", math.pi / 180.0), "_deg_s": ("deg/s", math.pi / 180.0)}
ACC_SUFFIXES = ("_mps2", "_m_s2")
TIME_NAMES = ("t", "t_s", "time_s", "time")
UNITS = {"rad/s": 1.0, "deg/s": math.pi / 180.0}
# Bounds on a CSV cell, as the calibration logs' (quetzal.calib.log_files): beyond any sensor or
# clock, so a stray 1e308 is refused by name rather than overflowing the Allan sums.
VALUE_LIMIT = 1e9
TIME_LIMIT = 1e10


class LogError(ValueError):
    """A log that cannot be read or analysed; the message is one line."""


@dataclass(frozen=True)
class Channels:
    """The axes of one log: ``data`` (N, k) in SI (rad/s, m/s^2), one column per name in ``names``."""

    names: tuple
    sensors: tuple
    data: np.ndarray
    sample_rate_hz: float
    kind: str
    notes: tuple = ()


def _rate_from_time(t: np.ndarray, what: str, first_row: int) -> float:
    """1 / period of uniform time stamps; ``first_row`` numbers t[0] in messages (a CSV's header is row 1)."""
    import numpy as np

    if not np.all(np.isfinite(t)):
        raise LogError(f"{what}: time is not finite at row {int(np.flatnonzero(~np.isfinite(t))[0]) + first_row}")
    dt = np.diff(t)
    if len(dt) == 0 or np.any(dt <= 0.0):
        row = int(np.flatnonzero(dt <= 0.0)[0]) + 1 + first_row if len(dt) else first_row
        raise LogError(f"{what}: time does not increase at row {row}")
    # Rounded time stamps wobble by a digit; a dropped or doubled sample moves a step by a whole period.
    med = float(np.median(dt))
    if np.any(np.abs(dt - med) > 0.5 * med):
        raise LogError(f"{what}: time is not uniformly sampled (steps from {dt.min():.6g} to {dt.max():.6g} s, "
                       f"median {med:.6g} s): samples are missing; resample the log, or give --rate to ignore t")
    return (len(t) - 1) / float(t[-1] - t[0])


def _gyro_unit(name: str, unit: str | None) -> tuple[str, float]:
    for suffix, found in GYRO_SUFFIXES.items():
        if name.endswith(suffix):
            if unit is not None and unit != found[0]:
                raise LogError(f"mixed units: column {name} is in {found[0]} but --unit says {unit}")
            return found
    if unit is None:
        raise LogError(f"the unit of gyro column {name!r} is unknown: name it *_rad_s or *_dps, or give --unit")
    return unit, UNITS[unit]


def _pick_columns(header: list[str], columns: str | None) -> list[tuple[str, str, str]]:
    """(channel name, sensor, column) for each axis found."""
    if columns is not None:
        names = [c.strip() for c in columns.split(",")]
        if len(names) not in (3, 6):
            raise LogError(f"--columns takes 3 gyro or 6 gyro and accelerometer names (empty to skip), "
                           f"got {len(names)}")
        chosen = [(f"{'gyro' if k < 3 else 'acc'}_{AXES[k % 3]}", "gyro" if k < 3 else "acc", n)
                  for k, n in enumerate(names) if n]
        for _, _, n in chosen:
            if n not in header:
                raise LogError(f"no column {n!r} in the log (it has: {', '.join(header)})")
        return chosen
    chosen = []
    for sensor, stems in (("gyro", [*GYRO_SUFFIXES, ""]), ("acc", [*ACC_SUFFIXES, ""])):
        for a in AXES:
            found = [f"{sensor}_{a}{s}" for s in stems if f"{sensor}_{a}{s}" in header]
            if len(found) > 1:
                raise LogError(f"columns {' and '.join(found)} both hold {sensor} {a}: choose with --columns")
            chosen += [(f"{sensor}_{a}", sensor, found[0])] if found else []
    if not chosen:
        raise LogError("no gyro or accelerometer columns: expected gyro_x_rad_s or gyro_x_dps ... and acc_x_mps2 "
                       f"..., or name them with --columns (the log has: {', '.join(header)})")
    return chosen


def _load_csv(path: Path, rate, columns, unit) -> Channels:
    import numpy as np

    try:
        with path.open(newline="", encoding="utf-8") as fh:
            rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise LogError(f"{path}: cannot read the log: {getattr(exc, 'strerror', None) or exc}") from None
    if len(rows) < 2:
        raise LogError(f"{path}: no data rows under a header")
    header = [h.strip() for h in rows[0]]
    bad = next((k for k, r in enumerate(rows[1:]) if len(r) != len(header)), None)
    if bad is not None:
        raise LogError(f"{path}: row {bad + 2} has {len(rows[bad + 1])} fields, the header {len(header)}")
    chosen = _pick_columns(header, columns)

    def column(name: str) -> np.ndarray:
        text = [r[header.index(name)].strip() for r in rows[1:]]
        try:
            values = np.array(text, dtype=float)
        except ValueError:
            k = next(k for k, v in enumerate(text) if not _is_float(v))
            raise LogError(f"{path}: row {k + 2}, column {name}: {text[k]!r} is not a number") from None
        if not np.all(np.isfinite(values)):
            raise LogError(f"{path}: row {int(np.flatnonzero(~np.isfinite(values))[0]) + 2}, column {name}: "
                           "not a finite number")
        limit = TIME_LIMIT if name in TIME_NAMES else VALUE_LIMIT
        big = np.flatnonzero(np.abs(values) > limit)
        if len(big):
            raise LogError(f"{path}: row {int(big[0]) + 2}, column {name}: {text[big[0]]} is not a physical value "
                           f"(|value| <= {limit:g})")
        return values

    gyro_units = {_gyro_unit(c, unit) for _, s, c in chosen if s == "gyro"}
    if len(gyro_units) > 1:
        raise LogError(f"{path}: mixed units in the gyro columns ({', '.join(sorted(u for u, _ in gyro_units))})")
    data = np.column_stack([column(c) * (_gyro_unit(c, unit)[1] if s == "gyro" else 1.0) for _, s, c in chosen])
    notes = []
    if rate is None:
        t_name = next((n for n in TIME_NAMES if n in header), None)
        if t_name is None:
            raise LogError(f"{path}: no time column ({' or '.join(TIME_NAMES)}): add one or give --rate")
        rate = _rate_from_time(column(t_name), str(path), 2)
        notes.append(f"sample rate from column {t_name}")
    return Channels(tuple(n for n, _, _ in chosen), tuple(s for _, s, _ in chosen), data, rate, "CSV", tuple(notes))


def _is_float(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def _load_npz(path: Path, rate) -> Channels:
    import tomllib

    import numpy as np

    from quetzal import sim
    from quetzal.sim import runner, structs

    try:
        log = sim.Log.load(path)
    except ValueError as exc:
        raise LogError(str(exc)) from None
    try:  # the accelerometer counts through the firmware's own chain, as the log's gyro_rate is
        text = log.scenario_text
        data = json.loads(text) if text.lstrip().startswith("{") else tomllib.loads(text)
        scenario = sim.parse_scenario(data, str(path))
        acc = runner.gyro_rates(structs.firmware_settings(scenario).acc, log.acc_raw)
    except (ValueError, tomllib.TOMLDecodeError) as exc:
        raise LogError(f"{path}: cannot rebuild the log's scenario to convert acc_raw: {exc}") from None
    notes = ["gyro: the firmware's gyro_rate; accelerometers: acc_raw through the firmware's chain"]
    moving = float(np.abs(log.omega).max()) if len(log) else 0.0
    if moving > 1e-6:
        notes.append(f"warning: the body turned during the log (up to {math.degrees(moving):.3g} deg/s): "
                     "the deviation includes that motion")
    if rate is None:
        rate = _rate_from_time(np.asarray(log.t), str(path), 0)
    names = tuple(f"{s}_{a}" for s in ("gyro", "acc") for a in AXES)
    return Channels(names, ("gyro",) * 3 + ("acc",) * 3, np.column_stack([log.gyro_rate, acc]), rate,
                    f"simulator log ({log.scenario})", tuple(notes))


def load_log(path, rate: float | None = None, columns: str | None = None, unit: str | None = None) -> Channels:
    """A CSV or a simulator log.npz as :class:`Channels`; :class:`LogError` (one line) when it cannot be used.

    Parameters
    ----------
    path : str or os.PathLike
        A CSV log or a simulator log.npz.
    rate : float or None, optional
        Sample rate, Hz; by default from the time column.
    columns : str or None, optional
        The CSV columns to analyse (CSV only).
    unit : str or None, optional
        The CSV readings' unit (CSV only).

    Returns
    -------
    Channels
        The channels to analyse, in SI units (rad/s, m/s^2), with the sample rate in Hz.

    Raises
    ------
    LogError
        When the file is missing or cannot be used.
    """
    path = Path(path)
    if not path.is_file():
        raise LogError(f"{path}: no such file")
    with path.open("rb") as fh:
        is_zip = fh.read(4) == b"PK\x03\x04"
    if is_zip or path.suffix == ".npz":
        if columns is not None or unit is not None:
            raise LogError("--columns and --unit apply to CSV logs; a simulator log names its own")
        return _load_npz(path, rate)
    return _load_csv(path, rate, columns, unit)
