"""What the gyro and accelerometer calibration files share: the numeric CSV table, the raw-unit
guess, a simulator log with its stored scenario, and writing the JSON. Each takes the topic's
error class, so its messages stay one line of that topic's error."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np

__all__ = ["is_sim_log", "read_table", "raw_unit", "load_sim_log", "write_json", "VALUE_LIMIT", "TIME_LIMIT"]

# Bounds on a CSV cell, far beyond any sensor (a 32-bit count, 1e9 deg/s or m/s^2) and any clock
# (1e10 s: Unix time in seconds fits), so that a stray 1e308 is refused by name instead of
# overflowing the fits' sums of squares.
VALUE_LIMIT = 1e9
TIME_LIMIT = 1e10


def is_sim_log(path, raw_unit: str, *, error) -> bool:
    """Whether ``path`` is a simulator log.npz (by its zip signature) rather than a CSV; a simulator log
    holds ADC counts, so another ``raw_unit`` than "auto" or "counts" is refused for it.

    Parameters
    ----------
    path : str or os.PathLike
        The log file.
    raw_unit : str
        The unit asked for the readings ("auto", "counts" or a physical unit).
    error : type
        The exception class to raise (the calling lab's error).

    Returns
    -------
    bool
        True for a simulator log.npz, False for anything else (read as a CSV).
    """
    path = Path(path)
    try:
        with path.open("rb") as fh:
            zipped = fh.read(4) == b"PK\x03\x04"
    except OSError as exc:
        raise error(f"{path}: cannot read it: {exc.strerror or exc}") from None
    if zipped and raw_unit not in ("auto", "counts"):
        raise error(f"mixed units: {path} is a simulator log, whose readings are ADC counts, not {raw_unit}")
    return zipped


def read_table(path, required: tuple, groups: tuple = (), optional: tuple = (), *, error) -> tuple[dict, list]:
    """A CSV log as {column: (N,) floats} for the required columns, the optional single columns
    present and each group of columns present in full (a partial group is an error), with the
    numbered data rows. Other columns are ignored. Time ``t`` must increase.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file (UTF-8, ``#`` comment lines allowed, a header line first).
    required : tuple of str
        Columns that must be present; must include "t" (s).
    groups : tuple of tuple of str, optional
        Column groups (e.g. gx, gy, gz) read when all present.
    optional : tuple of str, optional
        Single columns read when present.
    error : type
        The exception class to raise.

    Returns
    -------
    tuple of (dict, list)
        Column name -> values, numpy.ndarray shape (N,); and the N data rows as (line number, text).

    Raises
    ------
    error
        When the file cannot be read, lacks a column, has a partial group, fewer than 2 rows, a
        non-finite or unphysical value, or a time that does not increase.
    """
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8-sig").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{path}: cannot read it: {getattr(exc, 'strerror', None) or exc}") from None
    numbered = [(i + 1, s) for i, s in enumerate(lines) if s.strip() and not s.lstrip().startswith("#")]
    if not numbered:
        raise error(f"{path}: empty (no header line)")
    header = [h.strip() for h in numbered[0][1].split(",")]
    missing = [c for c in required if c not in header]
    if missing:
        raise error(f"{path}: missing column(s) {', '.join(missing)} (the header needs "
                    f"{', '.join(required)}; see docs/calibration.md)")
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise error(f"{path}: column {dup[0]} appears more than once")
    wanted = [*required, *(c for c in optional if c in header)]
    for group in groups:
        present = [c for c in group if c in header]
        if present and len(present) < len(group):
            raise error(f"{path}: has {', '.join(present)} but not all of {', '.join(group)}")
        wanted += present
    rows = numbered[1:]
    if len(rows) < 2:
        raise error(f"{path}: {len(rows)} data row(s); a log needs at least 2")
    data = _numbers(path, header, rows, [header.index(c) for c in wanted], error)
    col = {name: data[:, k] for k, name in enumerate(wanted)}
    for name in wanted:
        bad = np.flatnonzero(~np.isfinite(col[name]))
        if len(bad):
            raise error(f"{path}: line {rows[bad[0]][0]}, column {name}: {col[name][bad[0]]} (not a finite number)")
        limit = TIME_LIMIT if name == "t" else VALUE_LIMIT
        bad = np.flatnonzero(np.abs(col[name]) > limit)
        if len(bad):
            raise error(f"{path}: line {rows[bad[0]][0]}, column {name}: {col[name][bad[0]]:g} is not a physical "
                        f"value (|value| <= {limit:g})")
    back = np.flatnonzero(np.diff(col["t"]) <= 0)
    if len(back):
        k = int(back[0]) + 1
        raise error(f"{path}: time is not increasing at line {rows[k][0]} "
                    f"(t = {col['t'][k]:g} s after {col['t'][k - 1]:g} s)")
    return col, rows


def _numbers(path, header, rows, use, error) -> np.ndarray:
    width = len(header)
    for line, text in rows:
        if text.count(",") != width - 1:
            raise error(f"{path}: line {line} has {text.count(',') + 1} fields, the header {width}")
    try:
        return np.loadtxt([text for _, text in rows], delimiter=",", ndmin=2, dtype=float, usecols=use)
    except ValueError:
        pass
    for line, text in rows:  # loadtxt says what failed but not where: find it
        cells = text.split(",")
        for i in use:
            try:
                float(cells[i])
            except ValueError:
                what = "empty" if not cells[i].strip() else f"{cells[i].strip()!r} is not a number"
                raise error(f"{path}: line {line}, column {header[i]}: {what}") from None
    raise error(f"{path}: cannot read the numbers")


def raw_unit(path, raw: np.ndarray, asked: str, unit: str, prefix: str, *, error) -> str:
    """``asked`` ("counts", ``unit`` or "auto": whole numbers on every axis are counts).

    Parameters
    ----------
    path : str or os.PathLike
        The log, for messages.
    raw : numpy.ndarray, shape (N, 3)
        The readings.
    asked : str
        "auto", "counts" or ``unit``.
    unit : str
        The sensor's physical unit, e.g. "deg/s" or "m/s^2".
    prefix : str
        The columns' prefix ("g", "a"), for messages.
    error : type
        The exception class to raise.

    Returns
    -------
    str
        "counts" or ``unit``.

    Raises
    ------
    error
        For another ``asked``, or whole numbers on some axes and fractions on others.
    """
    if asked in ("counts", unit):
        return asked
    if asked != "auto":
        raise error(f"raw unit must be auto, counts or {unit}, got {asked!r}")
    whole = [bool(np.all(raw[:, i] == np.round(raw[:, i]))) for i in range(3)]
    if all(whole):
        return "counts"
    if any(whole):
        w, f = "xyz"[whole.index(True)], "xyz"[whole.index(False)]
        raise error(f"{path}: mixed units: {prefix}_{w} holds whole numbers (ADC counts?) but {prefix}_{f} "
                    f"has fractions ({unit}?); give all three in one unit, or name it with --raw-unit")
    return unit


def load_sim_log(path, *, error):
    """A simulator log.npz and its stored scenario, parsed: (Log, Scenario).

    Parameters
    ----------
    path : str or os.PathLike
        A simulator log.npz.
    error : type
        The exception class to raise.

    Returns
    -------
    tuple of (Log, Scenario)
        The log and the scenario it ran.

    Raises
    ------
    error
        When the file is not a log or its stored scenario does not parse.
    """
    from quetzal import sim
    from quetzal.sim.log import Log

    try:
        log = Log.load(path)
    except ValueError as exc:
        raise error(str(exc)) from None
    try:
        try:
            data = tomllib.loads(log.scenario_text)
        except tomllib.TOMLDecodeError:
            data = json.loads(log.scenario_text)  # scenarios built from a dict are stored as JSON
        sc = sim.parse_scenario(data, str(path))
    except (ValueError, TypeError) as exc:
        raise error(f"{path}: its stored scenario does not parse: {exc}") from None
    return log, sc


def write_json(path, doc: dict, *, error) -> None:
    """Writes ``doc`` to ``path`` as indented JSON; ``error`` (one line) if it cannot.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    doc : dict
        A JSON-ready document.
    error : type
        The exception class to raise.
    """
    try:
        Path(path).write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    except OSError as exc:
        raise error(f"cannot write {str(path)!r}: {exc.strerror or exc}") from None
