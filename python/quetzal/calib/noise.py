"""Noise characterisation of inertial sensors by the overlapping Allan deviation (IEEE Std 952 / 1554).

Pure functions on numpy arrays; reading logs (:mod:`quetzal.calib.noise_io`) and writing files
(:mod:`quetzal.cli.noise`) are the command line's job. A rate signal ``y`` (N,) sampled at
``f_s`` is one sensor axis in SI units: rad/s for a gyro, m/s^2 for an accelerometer. Three noise
terms are identified on its Allan deviation sigma(tau), each on the part of the curve whose
log-log slope is its own:

=================  =========  =====================================  ==========================
term               slope      model                                  read off at
=================  =========  =====================================  ==========================
white noise N      -1/2       sigma = N / sqrt(tau)                  tau = 1 s
bias instability   0          sigma_min = 0.664 B (flicker floor)    the curve's minimum
random walk K      +1/2       sigma = K sqrt(tau / 3)                tau = 3 s
=================  =========  =====================================  ==========================

N is in unit/sqrt(Hz) (= unit*sqrt(s): angle or velocity random walk), B in the unit, K in
unit/s/sqrt(Hz) (= unit/sqrt(s)). :func:`in_units` gives them in the datasheet units too.

The parts: :mod:`quetzal.calib.noise_allan` (the deviation and its interval),
:mod:`quetzal.calib.noise_terms` (the three terms) and :mod:`quetzal.calib.noise_report`
(units, Kalibr's file, the plot); every name is also here.
"""

from __future__ import annotations

from quetzal.calib.noise_allan import (  # noqa: F401
                                       MIN_SAMPLES,
                                       ONE_SIGMA,
                                       AllanDeviation,
                                       NoiseInputError,
                                       allan_deviation,
                                       cluster_sizes,
                                       edf_oadev,
                                       overlapping_adev,
)
from quetzal.calib.noise_report import figure, in_units, kalibr_yaml, unit_labels
from quetzal.calib.noise_terms import (  # noqa: F401
                                       FLICKER_FACTOR,
                                       MIN_RUN,
                                       MIN_SHARE,
                                       RW_MIN_M,
                                       SLOPE_TOLERANCE,
                                       AxisNoise,
                                       BiasInstability,
                                       SlopeFit,
                                       analyse_axis,
                                       resolution,
)

__all__ = ["NoiseInputError", "AllanDeviation", "SlopeFit", "BiasInstability", "AxisNoise", "cluster_sizes",
           "overlapping_adev", "edf_oadev", "allan_deviation", "analyse_axis", "in_units", "unit_labels",
           "resolution", "kalibr_yaml", "figure", "ONE_SIGMA", "FLICKER_FACTOR"]
