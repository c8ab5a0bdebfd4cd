"""The calibration lab: pure functions for the maths, file I/O apart, frozen dataclasses for results.

Gyro (docs/calibration.md, "Gyro calibration"): :func:`calibrate` fits the
paper's per-axis line or the full error model to the plateaus of rate-table logs
(:func:`read_log` reads CSV and simulator logs); :func:`static_bias` is the
boot-time bias at rest. The gyro's delay behind the table: :mod:`quetzal.calib.latency`.
Accelerometers: :mod:`quetzal.calib.acc`. Noise: :mod:`quetzal.calib.noise` (Allan deviation).
Motors and ESCs: :mod:`quetzal.calib.motors`. The commands are in quetzal.cli
(``calibrate_<topic>.py``, ``noise.py``, ``params.py``); nothing here imports them.

The names below are loaded on first use, so that the command line's start-up
(``quetzal --help``) does not pay for scipy.
"""

from importlib import import_module

_LAZY = {
    "AxisLine": "gyro", "GyroCalibration": "gyro", "apply_calibration": "gyro", "calibrate": "gyro",
    "fit_line": "gyro", "fit_paper": "gyro",
    "fit_full": "gyro_full",
    "calibration_document": "gyro_io", "read_csv": "gyro_io", "read_log": "gyro_io", "read_sim_log": "gyro_io",
    "GyroCalibrationError": "gyro_plateaus", "GyroRecord": "gyro_plateaus", "Plateau": "gyro_plateaus",
    "find_plateaus": "gyro_plateaus",
    "StaticBias": "gyro_static", "static_bias": "gyro_static",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'quetzal.calib' has no attribute {name!r}")
    value = getattr(import_module(f"quetzal.calib.{module}"), name)
    globals()[name] = value
    return value
