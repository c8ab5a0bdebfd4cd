"""The seed paper's printed numbers, recomputed, and its two verification runs on synthetic data.

Pure functions returning frozen dataclasses; ``quetzal paper`` prints them and
:mod:`quetzal.plots` draws them. Every figure that has a function in the C
core is computed there (rotor speeds, hover thrust, gyro conversion, the RK4
integrator), so the reproduction exercises the code that flies.

The parts: :mod:`quetzal.paper.printed` (the printed numbers and their status words),
:mod:`quetzal.paper.sensor` (the synthetic gyro through the C front end) and
:mod:`quetzal.paper.runs` (the rotating-table runs of §V.1). Every name is also here.
"""

from __future__ import annotations

from dataclasses import dataclass

from quetzal.paper.printed import (
    AXES,
    CAL_FULL_SCALE_DEG_S,
    PAPER_FIT_B,
    PAPER_FIT_M,
    PAPER_KV_RPM_PER_V,
    PAPER_MASS_KG,
    PRINTED_GAIN,
    PRINTED_OFFSET,
    ROUNDING_TOL,
    TABLE2_PRINTED,
    CalibrationRow,
    Comparison,
    HoverCheck,
    Table2Row,
    calibration_table,
    compare,
    hover_check,
    table2,
)
from quetzal.paper.runs import (
    ANGLE_OF_AXIS,
    AngleTrace,
    AxisSweep,
    Plateau,
    RampHoldRun,
    RateStepRun,
    calibration_sweep,
    ramp_hold_run,
    rate_step_run,
)
from quetzal.paper.sensor import SensorModel, convert_counts, gyro_settings, integrate_paper, synth_counts

__all__ = ["AXES", "ANGLE_OF_AXIS", "CAL_FULL_SCALE_DEG_S", "PAPER_FIT_B", "PAPER_FIT_M", "PAPER_KV_RPM_PER_V",
           "PAPER_MASS_KG", "PRINTED_GAIN", "PRINTED_OFFSET", "ROUNDING_TOL", "TABLE2_PRINTED", "Comparison",
           "compare", "CalibrationRow", "calibration_table", "Table2Row", "table2", "HoverCheck", "hover_check",
           "SensorModel", "gyro_settings", "synth_counts", "convert_counts", "integrate_paper", "Plateau",
           "RateStepRun", "rate_step_run", "AngleTrace", "RampHoldRun", "ramp_hold_run", "AxisSweep",
           "calibration_sweep", "PaperReport", "reproduce"]


@dataclass(frozen=True)
class PaperReport:
    model: SensorModel
    calibration: tuple[CalibrationRow, ...]
    table2: tuple[Table2Row, ...]
    hover: HoverCheck
    sweep: tuple[AxisSweep, ...]
    fig11: RateStepRun
    fig12: RampHoldRun


def reproduce(model: SensorModel = SensorModel(), ramp_rate_deg_s: float = 2.0) -> PaperReport:
    """Everything ``quetzal paper`` shows: the printed-number checks and the §V.1 runs."""
    return PaperReport(model, calibration_table(), table2(), hover_check(), calibration_sweep(model),
                       rate_step_run(model=model), ramp_hold_run(rate_deg_s=ramp_rate_deg_s, model=model))
