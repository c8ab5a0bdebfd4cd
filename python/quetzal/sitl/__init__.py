"""The SITL process: the firmware application (qz_node) and the simulated plant, paced to the
wall clock, speaking MAVLink 2 over UDP or a pseudo-terminal (``quetzal sitl``, docs/sitl.md).

Modules: ``engine`` (the C QsSitl and its parameter store), ``params_file`` (the atomic JSON
store), ``transport`` (UDP, and the XBee-like pseudo-terminal), ``frames`` (MAVLink frame
boundaries), ``process`` (the paced loop); the command is quetzal.cli.sitl. Nothing but pathlib is imported
here, so ``quetzal --help`` does not load the compiled core.
"""

from pathlib import Path

__all__ = ["DEFAULT_SCENARIO"]

# The stand the SITL flies when no scenario is given (quetzal sitl, the link bench).
DEFAULT_SCENARIO = Path(__file__).resolve().parents[3] / "scenarios" / "sitl-stand.toml"
