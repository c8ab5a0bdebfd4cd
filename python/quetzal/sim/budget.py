"""What a run will cost, worked out before it starts, and the limits it must stay within.

A scenario's keys are each in range, yet together they can ask for more than a machine has: a
million seconds logged at 1 kHz is 10^9 log rows, some 300 GiB. :func:`estimate` counts a run's
log rows, firmware ticks and plant steps from its duration, rates and plant step (pure Python, no
compiled core), and :func:`check` refuses a run above :class:`Limits` with :class:`RunTooLarge`,
a :class:`~quetzal.sim.schema.ScenarioError` whose one line says what to change. The limits are
documented in docs/scenarios.md ("Limits"); ``QUETZAL_SIM_MAX_MEMORY_GIB`` and
``QUETZAL_SIM_MAX_STEPS`` in the environment, or ``quetzal sim --max-memory`` and
``--max-steps``, move them.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from quetzal.sim.log import FIELDS
from quetzal.sim.scenario import Scenario
from quetzal.sim.schema import ScenarioError

__all__ = ["Cost", "Limits", "RunTooLarge", "estimate", "check", "DEFAULT_MAX_MEMORY_GIB", "DEFAULT_MAX_STEPS",
           "MEMORY_ENV", "STEPS_ENV"]

# 4 GiB leaves a 16-24 GiB workstation usable while a run's arrays are alive.
DEFAULT_MAX_MEMORY_GIB = 4.0
# 10^10 ticks and plant steps: a few hours at the loop's speed (docs/benchmarks.md), a bound on
# a typo (a duration in ms written as s) rather than on any real experiment.
DEFAULT_MAX_STEPS = 1e10
MEMORY_ENV = "QUETZAL_SIM_MAX_MEMORY_GIB"
STEPS_ENV = "QUETZAL_SIM_MAX_STEPS"
GIB = 2**30

# Bytes a log row needs beyond the log's own arrays: the gyro conversion's unique rows, sort order
# and inverse index (runner.gyro_rates).
WORK_BYTES_PER_ROW = 48
# matplotlib's copies of the plotted lines (quetzal.sim.plots draws every row), measured as the
# peak resident size of `quetzal sim` on the gimbal stand with and without plots: 1.5 kB a row.
PLOT_BYTES_PER_ROW = 1600
LOG_BYTES_PER_ROW = sum(np.dtype(f.dtype).itemsize * math.prod(f.columns) for f in FIELDS)


class RunTooLarge(ScenarioError):
    """A run above the memory or step limit, refused before anything is allocated or run."""


@dataclass(frozen=True)
class Cost:
    """A run's size: log rows, firmware ticks, the plant's internal RK4 steps and peak bytes."""

    rows: int
    ticks: int
    plant_steps: int
    memory_bytes: int

    @property
    def steps(self) -> int:
        """Ticks and plant steps together: what the run's time is proportional to.

        Returns
        -------
        int
            ``ticks + plant_steps``, compared with :attr:`Limits.max_steps`.
        """
        return self.ticks + self.plant_steps


@dataclass(frozen=True)
class Limits:
    """The largest run :func:`check` lets through. ``*_from`` say where each value came from."""

    max_memory_gib: float = DEFAULT_MAX_MEMORY_GIB
    max_steps: float = DEFAULT_MAX_STEPS
    memory_from: str = "the default"
    steps_from: str = "the default"

    @classmethod
    def from_environment(cls, environ=None) -> "Limits":
        """The defaults, with ``QUETZAL_SIM_MAX_MEMORY_GIB`` and ``QUETZAL_SIM_MAX_STEPS`` over them.

        Parameters
        ----------
        environ : mapping of str to str or None, optional
            The environment to read; None reads :data:`os.environ`. A variable that is empty or
            only whitespace counts as unset.

        Returns
        -------
        Limits
            With ``memory_from``/``steps_from`` naming the variable for each value it set.

        Raises
        ------
        ScenarioError
            (one line) When a set variable is not a positive finite number.
        """
        environ = os.environ if environ is None else environ
        limits = cls()
        if environ.get(MEMORY_ENV, "").strip():
            limits = limits.with_memory(_positive(environ[MEMORY_ENV], MEMORY_ENV), MEMORY_ENV)
        if environ.get(STEPS_ENV, "").strip():
            limits = limits.with_steps(_positive(environ[STEPS_ENV], STEPS_ENV), STEPS_ENV)
        return limits

    def with_memory(self, gib: float, origin: str) -> "Limits":
        """These limits with another memory limit.

        Parameters
        ----------
        gib : float
            The largest peak memory of a run, GiB (2**30 bytes).
        origin : str
            Where the value came from, for the refusal's message (e.g. "--max-memory").

        Returns
        -------
        Limits
            A new one; the step limit and its origin unchanged.
        """
        return Limits(gib, self.max_steps, origin, self.steps_from)

    def with_steps(self, steps: float, origin: str) -> "Limits":
        """These limits with another step limit.

        Parameters
        ----------
        steps : float
            The largest number of firmware ticks plus plant RK4 steps of a run.
        origin : str
            Where the value came from, for the refusal's message (e.g. "--max-steps").

        Returns
        -------
        Limits
            A new one; the memory limit and its origin unchanged.
        """
        return Limits(self.max_memory_gib, steps, self.memory_from, origin)


def _positive(text: str, name: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0.0):
        raise ScenarioError("environment", name, f"must be a positive number, got {text!r}")
    return value


def estimate(sc: Scenario, esc_frame_rate_hz: float, plots: bool = False) -> Cost:
    """The cost of running ``sc`` (as qs_run counts ticks and rows; plots: also drawing every row).

    The plant takes ceil(tick / plant_step_s) RK4 steps between ticks, plus at most one more at
    each ESC frame (``esc_frame_rate_hz``, the rate the plant's ESCs latch at) and at each change
    of a rate-table profile.

    Parameters
    ----------
    sc : Scenario
        The scenario: its duration (s), firmware rate (Hz), log rate (Hz), plant step (s) and mount.
    esc_frame_rate_hz : float
        Rate at which the plant's ESCs latch a new command, Hz.
    plots : bool, optional
        Count the memory for drawing every log row too.

    Returns
    -------
    Cost
        Log rows, firmware ticks, plant RK4 steps and peak memory in bytes.
    """
    rate = sc.firmware.rate_hz
    last_tick = math.floor(sc.duration_s * rate + 1e-6)  # as qs_run's ticks_in
    every = max(1, math.floor(rate / sc.log_rate_hz + 0.5))
    rows = last_tick // every + 1
    per_tick = math.ceil(1.0 / (rate * sc.plant_step_s) - 1e-9)
    plant_steps = last_tick * per_tick + math.ceil(sc.duration_s * esc_frame_rate_hz) + len(sc.mount.profile)
    row_bytes = LOG_BYTES_PER_ROW + WORK_BYTES_PER_ROW + (PLOT_BYTES_PER_ROW if plots else 0)
    return Cost(rows=rows, ticks=last_tick + 1, plant_steps=plant_steps, memory_bytes=rows * row_bytes)


def check(sc: Scenario, cost: Cost, limits: Limits) -> None:
    """RunTooLarge (one line: the estimate, the limit, where it came from, what to change) if the
    run is above ``limits``.

    Parameters
    ----------
    sc : Scenario
        The scenario, named in the error.
    cost : Cost
        Its size, from :func:`estimate`.
    limits : Limits
        The largest memory (GiB) and step count allowed.

    Raises
    ------
    RunTooLarge
        When ``cost.memory_bytes`` is above ``limits.max_memory_gib`` GiB or ``cost.steps`` above
        ``limits.max_steps``.
    """
    if cost.memory_bytes > limits.max_memory_gib * GIB:
        raise RunTooLarge(sc.source, "scenario", (
            f"the run needs about {cost.memory_bytes / GIB:.3g} GiB of memory for its {cost.rows:,} log rows, "
            f"above the limit of {limits.max_memory_gib:g} GiB ({limits.memory_from}); log less often "
            f"(scenario.log_rate_hz), run for less time, or raise the limit with --max-memory GIB or {MEMORY_ENV}"))
    if cost.steps > limits.max_steps:
        raise RunTooLarge(sc.source, "scenario", (
            f"the run takes about {cost.steps:.3g} steps ({cost.ticks:.3g} firmware ticks, {cost.plant_steps:.3g} "
            f"plant steps), above the limit of {limits.max_steps:.3g} ({limits.steps_from}); run for less time, "
            f"take a longer scenario.plant_step_s, or raise the limit with --max-steps N or {STEPS_ENV}"))
