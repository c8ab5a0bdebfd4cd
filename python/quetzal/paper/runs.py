"""The paper's verification runs on synthetic data (§V.1, Figs 10-12): the rotating table through
the modelled gyro, the real conversion and the paper's integrator."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from quetzal.paper.printed import AXES, CAL_FULL_SCALE_DEG_S, PRINTED_GAIN, PRINTED_OFFSET
from quetzal.paper.sensor import SensorModel, convert_counts, gyro_settings, integrate_paper, synth_counts

# The Euler angle a rotation about each body axis drives from level: index into QzEuler (psi, theta, phi).
ANGLE_OF_AXIS = {"x": ("phi", 2), "y": ("theta", 1), "z": ("psi", 0)}


def _table_run(axis: str, rate_deg_s: float, stop_s: float, end_s: float, model: SensorModel, stream: int):
    """One rotating-table run about ``axis``: samples at k*h, k = 1..N; the table turns while t <= stop.

    Returns the sample times, the commanded rate (deg/s) and the ADC counts of all three gyros.
    """
    if axis not in AXES:
        raise ValueError(f"axis must be one of {', '.join(AXES)}, got {axis!r}")
    if not (math.isfinite(rate_deg_s) and 0 < stop_s < end_s <= 3600):
        raise ValueError(f"need a finite rate and 0 < stop_s < end_s <= 3600 s, got rate {rate_deg_s}, "
                         f"stop_s={stop_s}, end_s={end_s}")
    h = model.sample_s
    t = np.arange(1, int(round(end_s / h)) + 1) * h
    commanded = np.where(t <= stop_s + 1e-9, rate_deg_s, 0.0)
    true = np.zeros((len(t), 3))
    true[:, AXES.index(axis)] = commanded
    counts = synth_counts(true, model, gyro_settings(), np.random.default_rng([model.seed, stream]))
    return t, commanded, counts


def _variants(model: SensorModel, axis: str) -> dict[str, object]:
    """The calibrations the runs compare: the fit's, none at all, none on the table axis only."""
    i = AXES.index(axis)
    m_axis = tuple(1.0 if k == i else model.m[k] for k in range(3))
    b_axis = tuple(0.0 if k == i else model.b[k] for k in range(3))
    return {"calibrated": gyro_settings(model.m, model.b),
            "uncalibrated (all axes)": gyro_settings(),
            f"uncalibrated {axis} only": gyro_settings(m_axis, b_axis)}


@dataclass(frozen=True)
class Plateau:
    label: str
    start_s: float
    end_s: float
    commanded_deg_s: float
    mean_deg_s: float
    mean_error_deg_s: float
    std_deg_s: float
    uncalibrated_mean_error_deg_s: float


@dataclass(frozen=True)
class RateStepRun:
    """Fig. 11: the table at ``rate_deg_s`` until ``stop_s``, then stopped; rates in deg/s."""

    axis: str
    rate_deg_s: float
    stop_s: float
    plateaus: tuple[Plateau, ...]
    t_s: np.ndarray = field(repr=False)
    commanded_deg_s: np.ndarray = field(repr=False)
    measured_deg_s: np.ndarray = field(repr=False)
    uncalibrated_deg_s: np.ndarray = field(repr=False)


def rate_step_run(rate_deg_s: float = 50.0, stop_s: float = 40.0, end_s: float = 60.0, axis: str = "x",
                  model: SensorModel = SensorModel(), guard_s: float = 0.5) -> RateStepRun:
    """Measured vs commanded rate; plateau statistics skip ``guard_s`` after each step."""
    t, commanded, counts = _table_run(axis, rate_deg_s, stop_s, end_s, model, stream=11)
    i = AXES.index(axis)
    measured = np.degrees(convert_counts(counts, gyro_settings(model.m, model.b))[1][:, i].astype(np.float64))
    raw = np.degrees(convert_counts(counts, gyro_settings())[1][:, i].astype(np.float64))
    plateaus = []
    for label, lo, hi in (("turning", 0.0, stop_s), ("stopped", stop_s, end_s)):
        sel = (t > lo + guard_s) & (t <= hi)
        if not sel.any():
            raise ValueError(f"the {label} plateau is shorter than the {guard_s} s guard")
        cmd = float(commanded[sel][0])
        plateaus.append(Plateau(label, lo, hi, cmd, float(measured[sel].mean()),
                                float(measured[sel].mean() - cmd), float(measured[sel].std()),
                                float(raw[sel].mean() - cmd)))
    return RateStepRun(axis, rate_deg_s, stop_s, tuple(plateaus), t, commanded, measured, raw)


@dataclass(frozen=True)
class AngleTrace:
    """One integration of the Fig. 12 run; angles in deg."""

    label: str
    at_stop_deg: float
    ramp_slope_deg_s: float   # least-squares slope while the table turns
    hold_drift_deg: float     # angle at the end minus angle at the stop
    angle_deg: np.ndarray = field(repr=False)


@dataclass(frozen=True)
class RampHoldRun:
    """Fig. 12: a constant rate until ``stop_s`` ramps the angle; stopped, it should hold."""

    axis: str
    angle: str
    rate_deg_s: float
    stop_s: float
    expected_at_stop_deg: float
    random_walk_1sigma_deg: float  # expected spread at the stop from the per-sample rate noise
    traces: tuple[AngleTrace, ...]  # calibrated, uncalibrated, uncalibrated on the table axis only
    t_s: np.ndarray = field(repr=False)
    expected_deg: np.ndarray = field(repr=False)

    def trace(self, label: str) -> AngleTrace:
        return next(tr for tr in self.traces if tr.label == label)


def ramp_hold_run(rate_deg_s: float = 2.0, stop_s: float = 38.0, end_s: float = 60.0, axis: str = "x",
                  model: SensorModel = SensorModel()) -> RampHoldRun:
    """The table turned at a constant rate, integrated by the paper's RK4 under each calibration."""
    t, _, counts = _table_run(axis, rate_deg_s, stop_s, end_s, model, stream=12)
    name, j = ANGLE_OF_AXIS[axis]
    expected = rate_deg_s * np.minimum(t, stop_s)
    k_stop = int(np.searchsorted(t, stop_s + 1e-9)) - 1
    traces, sample_std = [], 0.0
    for label, settings in _variants(model, axis).items():
        rate = convert_counts(counts, settings)[1]
        # Unwrapped so a ramp past 180 deg (or a biased yaw) still compares with the expected line.
        angle = np.degrees(np.unwrap(integrate_paper(rate, model.sample_s)[:, j]))
        slope = float(np.polyfit(t[: k_stop + 1], angle[: k_stop + 1], 1)[0])
        traces.append(AngleTrace(label, float(angle[k_stop]), slope, float(angle[-1] - angle[k_stop]), angle))
        if label == "calibrated":
            sample_std = float(np.degrees(rate[k_stop + 1:, AXES.index(axis)]).std())
    return RampHoldRun(axis, name, rate_deg_s, stop_s, float(expected[k_stop]),
                       sample_std * model.sample_s * math.sqrt(k_stop + 1), tuple(traces), t, expected)


@dataclass(frozen=True)
class AxisSweep:
    """Fig. 10 for one axis: the table stepped 0..50 deg/s, mean reading per step (deg/s)."""

    axis: str
    fit_m: float                    # least-squares refit of the synthetic readings
    fit_b: float
    full_scale_error_uncalibrated: float   # deg/s at the top step
    full_scale_error_calibrated: float     # with (1.10)-(1.12)'s m, b
    full_scale_error_printed: float        # with the printed (1.13)-(1.15)
    rates_deg_s: np.ndarray = field(repr=False)
    reading_deg_s: np.ndarray = field(repr=False)
    calibrated_deg_s: np.ndarray = field(repr=False)
    printed_deg_s: np.ndarray = field(repr=False)


def calibration_sweep(model: SensorModel = SensorModel(), samples_per_step: int = 200,
                      step_deg_s: float = 5.0) -> tuple[AxisSweep, ...]:
    """The §IV.1 calibration, one axis at a time, through the ADC and ``qz_gyro_convert``.

    Each step's readings are converted three ways: uncalibrated, with the fit's
    own constants, and with the printed normalised constants (erratum 3).
    """
    if samples_per_step < 1:
        raise ValueError(f"samples_per_step must be at least 1, got {samples_per_step}")
    rates = np.arange(0.0, CAL_FULL_SCALE_DEG_S + 1e-9, step_deg_s)
    fitted = gyro_settings(model.m, model.b)
    printed = gyro_settings([1.0 / float(g) for g in PRINTED_GAIN], [float(b) for b in PRINTED_OFFSET])
    rng = np.random.default_rng([model.seed, 10])
    out = []
    for i, axis in enumerate(AXES):
        true = np.zeros((len(rates) * samples_per_step, 3))
        true[:, i] = np.repeat(rates, samples_per_step)
        counts = synth_counts(true, model, fitted, rng)
        reading, rate_fit = convert_counts(counts, fitted)
        rate_printed = convert_counts(counts, printed)[1]

        def per_step(x):  # used only in this iteration
            return x[:, i].astype(np.float64).reshape(len(rates), samples_per_step).mean(axis=1)  # noqa: B023

        m_fit, b_fit = np.polyfit(true[:, i], reading[:, i], 1)
        r, c, p = per_step(reading), np.degrees(per_step(rate_fit)), np.degrees(per_step(rate_printed))
        out.append(AxisSweep(axis, float(m_fit), float(b_fit), float(r[-1] - rates[-1]),
                             float(c[-1] - rates[-1]), float(p[-1] - rates[-1]), rates, r, c, p))
    return tuple(out)
