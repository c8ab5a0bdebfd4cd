"""The rate-table protocols of ``quetzal bench calib``, the simulated gyro they run on, and their floors.

A protocol is the sequence of 30 s plateau rates of one run; each seed runs it on the six
mountings ``x, -x, y, -y, z, -z`` (the table's vertical axis along that sensor axis, so the
negative mountings put gravity on the other side and turn the other way).

- ``recommended``: ``0, +150, 0, -150, 0, +300, 0, -300, 0, +600, 0, -600, 0`` deg/s, what a
  calibration lab would run on this sensor (docs/calibration.md, "A rate-table protocol"). The
  scale and cross-axis errors go as 1 / the rate spread sqrt(sum r^2), so the top rate does the
  work (600 deg/s: inside a quadrotor's flight envelope and 57 % of the ADC's negative range);
  150 and 300 check the linearity the fit assumes. A rest plateau between every two turning ones
  pins the bias walk on both sides of each, and +r next to -r makes a drift's slope cancel in the
  scale (from their difference) and the bias (from their sum).
- ``legacy``: ``0, 20, 50, 100, 0`` deg/s, the paper-like protocol the bench ran first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# The simulated gyro, set explicitly so the truth does not lean on C defaults: the paper's
# scale and bias ((1.10)-(1.12)), a few mrad of cross-axis coupling (misalignment[i][j] is the
# part of rate j read on axis i), and the paper's chain (docs/sensors.md).
TRUE_SCALE = (0.64, 0.63, 0.627)
TRUE_BIAS_DPS = (0.273, -0.090, 9.045)
TRUE_MISALIGNMENT = ((0.0, 0.004, -0.003), (0.005, 0.0, 0.006), (-0.004, 0.003, 0.0))
ZERO_V, SENSITIVITY_V, VREF_V, FULL_SCALE = 1.35, 0.002, 3.3, 1023
# The simulator's default gyro noise (qs_imu_default_params), which the bench keeps.
NOISE_DENSITY, BIAS_RW_DENSITY = 0.05, 0.005  # deg/s/sqrt(Hz), deg/s/sqrt(s) of reading
# 400 Hz: the default 0.05 deg/s/sqrt(Hz) is then 1.0 deg/s (0.62 count) per sample, and a
# Gaussian of sigma counts leaves at most exp(-2 pi^2 sigma^2)/pi counts of quantisation bias
# on a mean: 5e-4 count = 4e-4 deg/s of rate, far under the targets (at 200 Hz, sigma = 0.44
# count leaves 0.007 count = 0.018 deg/s, above the bias target). The white noise on a 30 s
# mean does not depend on the rate, so nothing else is gained by going faster.
RATE_HZ = 400.0
PLATEAU_S = 30.0
# The plateau finder's default settling margin, dropped after the first sample of a plateau.
SETTLE_S = 0.5
TABLE_AXES = ("x", "-x", "y", "-y", "z", "-z")
GRAVITY = 9.80665


@dataclass(frozen=True)
class Protocol:
    """One run's plateau rates in order (deg/s about the table axis, ``PLATEAU_S`` each)."""

    name: str
    rates_dps: tuple
    summary: str

    @property
    def turning(self) -> tuple:
        return tuple(r for r in self.rates_dps if r != 0.0)


PROTOCOLS = {
    "recommended": Protocol("recommended", (0.0, 150.0, 0.0, -150.0, 0.0, 300.0, 0.0, -300.0, 0.0, 600.0, 0.0,
                                            -600.0, 0.0),
                            "rest between every two turning plateaus, each rate both ways, up to 600 deg/s"),
    "legacy": Protocol("legacy", (0.0, 20.0, 50.0, 100.0, 0.0), "the paper-like steps, one way per mounting"),
}


def true_model() -> tuple[np.ndarray, np.ndarray]:
    """The simulated gyro as ``raw = S @ rate + b``: S (3, 3) counts per deg/s, b (3,) counts."""
    k = FULL_SCALE / VREF_V
    m = np.eye(3) + np.array(TRUE_MISALIGNMENT) * (1.0 - np.eye(3))
    return k * SENSITIVITY_V * np.diag(TRUE_SCALE) @ m, k * (ZERO_V + SENSITIVITY_V * np.array(TRUE_BIAS_DPS))


def scenario(axis: str, seed: int, rate_hz: float = RATE_HZ, random_walk: bool = True,
             protocol: str = "recommended") -> dict:
    """One rate-table run about ``axis`` as a parse_scenario dict."""
    rates = PROTOCOLS[protocol].rates_dps
    gyro = {"scale": list(TRUE_SCALE), "bias": list(TRUE_BIAS_DPS),
            "misalignment": [list(r) for r in TRUE_MISALIGNMENT],
            "zero_v": ZERO_V, "sensitivity_v": SENSITIVITY_V, "adc_vref_v": VREF_V, "adc_full_scale": FULL_SCALE,
            "noise_density": [NOISE_DENSITY] * 3, "bias_rw_density": [BIAS_RW_DENSITY if random_walk else 0.0] * 3}
    return {"scenario": {"name": f"bench-calib-{axis}", "duration_s": PLATEAU_S * len(rates), "seed": seed},
            "mount": {"kind": "rate_table", "table_axis_body": axis,
                      "profile": [{"t_s": PLATEAU_S * i, "rate_dps": r} for i, r in enumerate(rates)]},
            "sensors": {"gyro": gyro}, "airframe": {"gravity_mps2": GRAVITY},
            "firmware": {"rate_hz": rate_hz}}


def sample_noise_counts(rate_hz: float = RATE_HZ) -> float:
    """Per-sample noise of a reading in counts: the white noise and the ADC's 1/sqrt(12) count."""
    per_dps = FULL_SCALE / VREF_V * SENSITIVITY_V
    return math.hypot(NOISE_DENSITY * math.sqrt(rate_hz) * per_dps, 1.0 / math.sqrt(12.0))


def turn_on_bias_floor_dps(rate_hz: float = RATE_HZ, runs: int = len(TABLE_AXES)) -> np.ndarray:
    """1-sigma floor (3,) of the turn-on bias, deg/s of rate, under the bias random walk.

    The walk (density q) starts at the turn-on bias and is seen through white noise of density
    n (quantisation included). However long a run, only its first ~n/q = 10 s say where it
    started: the error of a random walk's value at the edge of its record is the steady-state
    Kalman variance q n, plus q^2 times the settling margin that the plateau finder drops before
    the first sample. Each run turns on once, so ``runs`` of them average it down by sqrt(runs);
    the protocol (rates, order, plateau length) cannot change it.
    """
    n = sample_noise_counts(rate_hz) / (FULL_SCALE / VREF_V * SENSITIVITY_V) / math.sqrt(rate_hz)
    q = BIAS_RW_DENSITY
    per_run = math.sqrt(q * n + q * q * SETTLE_S)
    return per_run / np.array(TRUE_SCALE) / math.sqrt(runs)


def worst_of(count: int, sigma: float, prob: float = 0.5) -> float:
    """The |error| that the largest of ``count`` independent N(0, sigma) stays under with ``prob``."""
    from scipy.stats import norm

    return float(sigma * norm.ppf(0.5 + 0.5 * prob ** (1.0 / count)))
