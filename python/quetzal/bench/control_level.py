"""The calibrations ``quetzal bench control`` runs before its calibrated hovers (see control.py).

The six-position accelerometer calibration on the simulated rate table, and the firmware's board-level
calibration at rest under the tether.
"""

from __future__ import annotations

import numpy as np

from quetzal.bench.control_cases import _scenario

LEVEL_REST_S = 20.0  # still before the level calibration: the rest bias estimate has settled (docs/calibration.md)


def acc_calibration() -> dict:
    """[firmware.acc] from `quetzal calibrate acc`'s fit of six 10 s rest positions on the simulated rate
    table (axes x, -x, y, -y, z, -z: the accelerometer six-position calibration of docs/calibration.md),
    the same simulated sensor as the hover's (its errors are parameters, not drawn per seed)."""
    from quetzal import sim
    from quetzal.calib import acc, acc_io, params
    from quetzal.sim.scenario import parse_scenario

    records = []
    for axis in ("x", "-x", "y", "-y", "z", "-z"):
        sc = parse_scenario({"scenario": {"name": f"acc-{axis}", "duration_s": 10.0, "seed": 11},
                             "mount": {"kind": "rate_table", "table_axis_body": axis,
                                       "profile": [{"t_s": 0.0, "rate_dps": 0.0}]},
                             "firmware": {"rate_hz": 400.0}})
        records.append(acc_io.record_from_sim(sim.run(sc), sc, axis))
    cal = acc.calibrate(records, "full")
    matrix, bias = params.acc_in_readings(acc_io.calibration_document(cal, records), params.default_acc_chain())
    return {"cal_matrix": [list(map(float, row)) for row in matrix], "cal_bias": [float(b) for b in bias]}


def level_offsets(sc, log) -> tuple[float, float]:
    """The firmware's own level calibration (qz_vehicle_level_offsets) at the end of a rest run: the run's
    logged ADC counts (every tick: log_rate_hz = the firmware rate) replayed through a fresh QzVehicle with the
    scenario's settings, which is the lockstep run's firmware state, then the offsets in rad (roll, pitch)."""
    from quetzal.core import ffi, lib
    from quetzal.sim import structs

    v, out, inp = ffi.new("QzVehicle *"), ffi.new("QzVehicleOutputs *"), ffi.new("QzVehicleInputs *")
    if lib.qz_vehicle_init(v, ffi.new("QzVehicleSettings *", structs.firmware_settings(sc))) != lib.QZ_OK:
        raise RuntimeError("level calibration: the firmware refuses the scenario's settings")
    inp.link_ok, inp.battery_v = True, float("nan")
    for t_us, gyro, acc in zip(np.rint(np.asarray(log.t) * 1e6).astype(np.uint64), np.asarray(log.gyro_raw),
                               np.asarray(log.acc_raw)):
        inp.time_us, inp.gyro_counts, inp.acc_counts = int(t_us), gyro.tolist(), acc.tolist()
        lib.qz_step(v, inp, out)
    off = ffi.new("float[2]")
    if lib.qz_vehicle_level_offsets(v, off) != lib.QZ_OK:
        raise RuntimeError("level calibration refused: the estimator is not settled at rest")
    return float(off[0]), float(off[1])


def level_calibration(esc: dict, rest_s: float = LEVEL_REST_S) -> list[float]:
    """[firmware] level_rad: the vehicle still on the ground under its tether for rest_s, then the level
    calibration, as `PREFLIGHT_CALIBRATION` param5 = 2 runs it (docs/calibration.md, "Board level")."""
    from quetzal import sim

    sc = _scenario(esc, [], {"kind": "tether", "tether_length_m": 1.0}, rest_s, fly=False)
    return list(level_offsets(sc, sim.run(sc)))
