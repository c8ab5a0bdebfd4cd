"""The synthetic gyro of the §V.1 runs: true rates -> the modelled sensor and 10-bit ADC -> the C
core's ``qz_gyro_convert``, and the paper's RK4 on the rates it returns."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quetzal.attitude import paper_euler
from quetzal.core import ffi, lib
from quetzal.paper.printed import PAPER_FIT_B, PAPER_FIT_M


@dataclass(frozen=True)
class SensorModel:
    """The synthetic sensor: reading = m * rate + b + N(0, noise^2) deg/s, sampled every sample_s."""

    m: tuple[float, float, float] = PAPER_FIT_M
    b: tuple[float, float, float] = PAPER_FIT_B
    noise_deg_s: float = 0.8  # ~0.5 ADC count: enough to dither the ~1.6 deg/s count
    sample_s: float = 0.1
    seed: int = 2011


def gyro_settings(m=None, b=None):
    """A ``QzGyroSettings *``: the C defaults, with the per-axis calibration (m, b) when given."""
    settings = ffi.new("QzGyroSettings *")
    settings[0] = lib.qz_gyro_default_settings()
    if m is not None:
        if lib.qz_gyro_set_axis_calibration(settings, ffi.new("float[3]", list(m)),
                                            ffi.new("float[3]", list(b))) != lib.QZ_OK:
            raise ValueError(f"calibration m={m}, b={b} refused by the gyro front end")
    return settings


def synth_counts(rate_deg_s: np.ndarray, model: SensorModel, settings, rng) -> np.ndarray:
    """(N, 3) true rates, deg/s -> (N, 3) uint16 ADC counts of the modelled sensor and ADC."""
    reading = np.asarray(model.m) * rate_deg_s + np.asarray(model.b)
    reading = reading + rng.normal(0.0, model.noise_deg_s, size=reading.shape)
    zero = np.array([settings.zero_rate_v[i] for i in range(3)])
    sens = np.array([settings.sensitivity_v_per_unit[i] for i in range(3)])
    full = int(settings.adc_full_scale)
    counts = np.rint((zero + sens * reading) / settings.adc_vref_v * full)
    return np.clip(counts, 0, full).astype(np.uint16)


def convert_counts(counts: np.ndarray, settings) -> tuple[np.ndarray, np.ndarray]:
    """ADC counts through ``qz_gyro_convert``: (reading deg/s, rate rad/s), both (N, 3)."""
    reading = np.empty(counts.shape, dtype=np.float64)
    rate = np.empty(counts.shape, dtype=np.float32)
    c_counts = ffi.new("uint16_t[3]")
    for k, row in enumerate(counts.tolist()):
        c_counts[0:3] = row
        s = lib.qz_gyro_convert(settings, c_counts)
        reading[k] = (s.reading.x, s.reading.y, s.reading.z)
        rate[k] = (s.rate.x, s.rate.y, s.rate.z)
    return reading, rate


def integrate_paper(rate_rad_s: np.ndarray, dt_s: float) -> np.ndarray:
    """The paper's RK4 (h = 0.1 s, the sample held over its interval) from level: (N, 3) [psi, theta, phi] rad."""
    return paper_euler(rate_rad_s, 1.0 / dt_s, step_s=0.1, rates="hold")
