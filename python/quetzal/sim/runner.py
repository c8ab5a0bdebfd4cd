"""One scenario, run in pieces of bounded work: :func:`run` returns the :class:`~quetzal.sim.log.Log`;
:func:`summarize` condenses it."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from quetzal.core import ffi, lib
from quetzal.sim import structs
from quetzal.sim.budget import Limits, check, estimate
from quetzal.sim.log import FIELDS, FLAG_NAMES, Log, attitude_error
from quetzal.sim.scenario import Scenario, load_scenario
from quetzal.sim.schema import ScenarioError

__all__ = ["run", "summarize", "Summary", "gyro_rates", "CHUNK_STEPS"]

_CTYPES = {"f8": "double *", "u1": "uint8_t *", "u2": "uint16_t *", "u4": "uint32_t *", "i1": "int8_t *"}
_DERIVED = ("gyro_rate",)  # computed here, not by qs_run
# Ticks and plant steps per qs_run_advance call: a few tenths of a second of work at the loop's
# speed, so that SIGINT or SIGTERM (whose Python handlers run between C calls) stops a run at once,
# while the calls themselves cost nothing next to the work in them.
CHUNK_STEPS = 200_000


def run(scenario: Scenario | str | Path, limits: Limits | None = None, *, plots: bool = False,
        chunk_ticks: int | None = None) -> Log:
    """Runs a scenario (a :class:`Scenario`, or the path of a scenario file) to its end.

    The lockstep run (plant, IMU, firmware tick, script) is ``qs_run_start`` and then
    ``qs_run_advance`` calls of at most :data:`CHUNK_STEPS` ticks and plant steps each (or
    ``chunk_ticks`` ticks); the GIL is released during each, and a signal's Python handler (a
    KeyboardInterrupt on SIGINT) runs between them. However the run is cut, the same scenario
    and seed give the same arrays, bit for bit.

    Before anything is allocated the run's memory and step count are estimated
    (:func:`quetzal.sim.budget.estimate`; ``plots``: also the memory to draw every row) and
    checked against ``limits`` (default: :meth:`Limits.from_environment`).

    Parameters
    ----------
    scenario : Scenario, str or pathlib.Path
        The scenario, or the path of its TOML file.
    limits : Limits, optional
        The memory and step limits; None: :meth:`Limits.from_environment`.
    plots : bool
        Count the memory to draw every row into the estimate (the command line plots the run).
    chunk_ticks : int, optional
        Firmware ticks per ``qs_run_advance`` call; None: up to :data:`CHUNK_STEPS`.

    Returns
    -------
    Log
        The run's arrays, one row per log sample (``scenario.log_rate_hz``), SI units: e.g.
        ``t`` (N,) s, ``q`` and ``q_est`` (N, 4) true and estimated attitude, ``motor_w`` (N, 4)
        rad/s, ``esc_duty`` (N, 4), ``vbat`` (N,) V (:data:`FIELDS` lists them all).

    Raises
    ------
    RunTooLarge
        A ScenarioError: the run is above the memory or step limit (one line saying which).
    ScenarioError
        For a bad file, or parameters the C side refuses (one line naming the key).
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    built = structs.build(sc)
    cost = estimate(sc, float(built.scenario.plant.vehicle.esc_rate_hz), plots=plots)
    check(sc, cost, limits if limits is not None else Limits.from_environment())
    rows = lib.qs_log_rows(built.scenario)
    arrays = {f.name: np.zeros((rows, *f.columns), dtype=f.dtype) for f in FIELDS if f.name not in _DERIVED}
    log = ffi.new("QsLog *")
    log.capacity = rows
    buffers = []  # the from_buffer objects must outlive the run: the casts do not keep them
    for name, arr in arrays.items():
        buffers.append(ffi.from_buffer(arr))
        setattr(log, name, ffi.cast(_CTYPES[arr.dtype.str[1:]], buffers[-1]))
    err = ffi.new("char[]", structs.ERR_LEN)
    state = ffi.new("QsRun *")
    start = time.perf_counter()
    if lib.qs_run_start(state, built.scenario, log, err, structs.ERR_LEN) != 0:
        raise ScenarioError(sc.source, "run", structs.c_error(err))
    if chunk_ticks is None:
        chunk_ticks = max(1, CHUNK_STEPS * cost.ticks // max(cost.steps, 1))
    chunk_ticks = min(max(1, int(chunk_ticks)), 2**63 - 1)
    while lib.qs_run_advance(state, chunk_ticks) > 0:
        pass
    wall_s = time.perf_counter() - start
    arrays = {name: arr[: log.count] for name, arr in arrays.items()}
    for arr in arrays.values():
        arr.flags.writeable = False  # the Log keeps them as they are, without a copy
    arrays["gyro_rate"] = gyro_rates(built.scenario.firmware.gyro, arrays["gyro_raw"])
    return Log(sc.name, sc.mount.kind, sc.text, wall_s, **arrays)


def gyro_rates(settings, counts: np.ndarray) -> np.ndarray:
    """Calibrated body rates (N, 3) rad/s the firmware computes from ADC counts (qz_gyro_convert).

    Quantised counts repeat, so each distinct row is converted once.

    Parameters
    ----------
    settings : QzGyroSettings
        The firmware's gyro settings (cffi struct value): sensitivity, offsets and calibration.
    counts : array_like of uint16, shape (N, 3) or (..., 3)
        Raw ADC counts of the three gyro axes.

    Returns
    -------
    numpy.ndarray, shape (N, 3)
        Body rates (omega_x, omega_y, omega_z), rad/s, float64, one row per row of ``counts``.
    """
    unique, inverse = np.unique(np.asarray(counts, np.uint16).reshape(-1, 3), axis=0, return_inverse=True)
    gyro = ffi.new("QzGyroSettings *", settings)
    row = ffi.new("uint16_t[3]")
    rates = np.empty((len(unique), 3))
    for i, c in enumerate(unique):
        row[0], row[1], row[2] = (int(x) for x in c)
        r = lib.qz_gyro_convert(gyro, row).rate
        rates[i] = (r.x, r.y, r.z)
    return rates[inverse.reshape(-1)]


@dataclass(frozen=True)
class Summary:
    """A run in a few numbers, for the command line (units in the names)."""

    scenario: str
    mount: str
    duration_s: float
    rows: int
    wall_s: float
    realtime_factor: float
    final_attitude_error_deg: float
    max_attitude_error_deg: float
    vbat_min_v: float
    ibat_max_a: float
    soc_final: float
    motor_rpm_max: float
    height_max_m: float
    time_armed_s: float
    flags: tuple


def summarize(log: Log) -> Summary:
    """A run in a few numbers; the attitude error is the firmware estimate against the true attitude
    relative to the start.

    Parameters
    ----------
    log : Log
        A run's log, as :func:`run` returns it.

    Returns
    -------
    Summary
        Duration, rows, wall time, attitude error (final, max) in deg, battery minimum voltage and
        maximum current, state of charge, top motor speed; the units are in the field names.
    """
    duration = float(log.t[-1] - log.t[0]) if len(log) else 0.0
    error = np.degrees(attitude_error(log)) if len(log) else np.zeros(1)
    step = duration / (len(log) - 1) if len(log) > 1 else 0.0
    seen = int(np.bitwise_or.reduce(log.fw_flags)) if len(log) else 0
    return Summary(
        scenario=log.scenario, mount=log.mount, duration_s=duration, rows=len(log), wall_s=log.wall_s,
        realtime_factor=duration / log.wall_s if log.wall_s > 0 else float("inf"),
        final_attitude_error_deg=float(error[-1]), max_attitude_error_deg=float(np.nanmax(error)),
        vbat_min_v=float(log.vbat.min()), ibat_max_a=float(log.ibat.max()), soc_final=float(log.soc[-1]),
        motor_rpm_max=float(log.motor_w.max() * 60.0 / (2.0 * np.pi)), height_max_m=float(-log.pos[:, 2].min()),
        time_armed_s=float(np.count_nonzero(log.armed) * step),
        flags=tuple(name for bit, name in enumerate(FLAG_NAMES) if seen & (1 << bit)))
