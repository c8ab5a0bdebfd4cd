"""Synthetic rate-table runs and simulator logs shared by the gyro calibration tests (test_calib_gyro_*.py).

The truth they are made from is written out here: the paper's printed fits (1.10)-(1.12), a full
error model with known cross-axis terms, and the default chain's counts per deg/s.
"""

import math

import numpy as np
from scipy import signal

from quetzal import sim
from quetzal.calib import GyroRecord, read_sim_log

PAPER_M = np.array([0.64, 0.63, 0.627])
PAPER_B = np.array([0.273, -0.090, 9.045])
PAPER_RATES = np.arange(0.0, 51.0, 5.0)
COUNTS_PER_DPS = 1023 / 3.3 * 0.002  # the default chain: 2 mV per deg/s of reading, 10 bits at 3.3 V
ZERO_COUNTS = 1.35 / 3.3 * 1023
AXES = "xyz"


def table_record(rng, rates, axis, s, b, dwell_s=6.0, rate_hz=20.0, noise=0.2, tau_s=0.15, t0=0.0, temp=None,
                 force=None, source="synthetic"):
    """A rate-table run: the set-point steps through ``rates`` (deg/s) about ``axis``, the table follows it
    as a first-order lag, and the reading is s @ rate + b (+ force/temperature terms) + white noise."""
    n = int(dwell_s * rate_hz)
    sp = np.repeat(np.asarray(rates, float), n)
    a = math.exp(-1.0 / (rate_hz * tau_s))
    follow, _ = signal.lfilter([1 - a], [1, -a], sp, zi=[a * sp[0]])
    ref = np.zeros((len(sp), 3))
    ref[:, AXES.index(axis)] = follow
    raw = ref @ np.asarray(s).T + b + noise * rng.standard_normal(ref.shape)
    if force is not None:
        raw += np.asarray(force[0]) @ np.asarray(force[1]).T  # (f, G)
    temp_c = None
    if temp is not None:
        temp_c, coeffs = np.interp(np.arange(len(sp)), [0, len(sp) - 1], temp[0]), np.asarray(temp[1])
        raw += (temp_c[:, None] - temp[2]) ** np.arange(1, coeffs.shape[1] + 1) @ coeffs.T
    f = None if force is None else np.broadcast_to(force[0], ref.shape)
    return GyroRecord(t0 + np.arange(len(sp)) / rate_hz, ref, raw, "deg/s", temp_c=temp_c, force_mps2=f,
                      source=source)


S_TRUE = np.array([[0.640, 0.004, -0.003], [-0.002, 0.630, 0.005], [0.003, -0.004, 0.627]])
B_TRUE = np.array([0.273, -0.090, 9.045])
FULL_RATES = (0.0, 20.0, -20.0, 40.0, -40.0, 0.0)


def full_records(rng, noise=0.3, s=S_TRUE, b=B_TRUE):
    return [table_record(rng, FULL_RATES, a, s, b, noise=noise, t0=100.0 * i, source=f"run-{a}")
            for i, a in enumerate(AXES)]


SHORT_PROFILE = [{"t_s": 0.0, "rate_dps": 0.0}, {"t_s": 5.0, "rate_dps": 10.0}, {"t_s": 10.0, "rate_dps": 20.0}]


def table_scenario(axis="x", gyro=None, seed=11, profile=SHORT_PROFILE, duration=15.0):
    return sim.parse_scenario({
        "scenario": {"duration_s": duration, "seed": seed},
        "mount": {"kind": "rate_table", "table_axis_body": axis, "profile": profile},
        "sensors": {"gyro": gyro or {}},
        "firmware": {"rate_hz": 100.0, "estimator": "paper"}}, f"table-{axis}")


def sim_record(tmp_path, scenario):
    path = tmp_path / f"{scenario.name}-{scenario.seed}.npz"
    sim.run(scenario).save(path)
    return read_sim_log(path), path
