"""The simulator: scenario files -> a lockstep C run (plant + IMU + the real firmware tick) -> a log.

``load_scenario(path)`` / ``parse_scenario(dict)`` check a scenario (pure Python,
no compiled core); ``run(scenario)`` checks its cost against the memory and step
limits (:mod:`quetzal.sim.budget`), runs it in pieces of bounded work (so a
signal stops it) and returns a :class:`Log` of numpy arrays; :mod:`quetzal.sim.plots` draws it.
The file format and the log's fields are documented in docs/scenarios.md.

``run`` and ``summarize`` (in :mod:`quetzal.sim.runner`) load lazily: importing
``quetzal.sim`` to check a file does not need the compiled core.
"""

from quetzal.sim.budget import Limits, RunTooLarge
from quetzal.sim.log import FIELDS, Log
from quetzal.sim.scenario import Command, Firmware, Mount, Scenario, Sensors, load_scenario, parse_scenario
from quetzal.sim.schema import ScenarioError

__all__ = ["ScenarioError", "RunTooLarge", "Limits", "Scenario", "Mount", "Sensors", "Firmware", "Command",
           "load_scenario", "parse_scenario", "run", "summarize", "Summary", "Log", "FIELDS"]


def __getattr__(name):
    if name in ("run", "summarize", "Summary"):
        from quetzal.sim import runner

        return getattr(runner, name)
    raise AttributeError(f"module 'quetzal.sim' has no attribute {name!r}")
