"""The ``quetzal`` command.

Each subcommand is a module with a ``register(subparsers)`` that adds its parser and sets ``run``
to a function taking the parsed arguments and returning an exit code: ``paper``, ``sim``, ``hil`` and
``bench`` here, the others in their own packages (e.g. quetzal.calib.cli_gyro, quetzal.gcs.cli_gcs),
imported by ``_registered`` only when the parser is built. Adding a subcommand means listing it in
``_COMMANDS``. Heavy modules (numpy, matplotlib, the compiled core) are imported inside the ``run``
functions so ``--help`` is instant and works before the core is built.

Exit codes: 0 success, 1 the work failed, 2 bad input (one line on stderr).

The names below from quetzal.cli.common (and ``_scenario_path``, which ``quetzal params`` shares)
are what the subcommands' modules import as ``from quetzal.cli import ...``.
"""

from __future__ import annotations

import argparse
import os
import sys

import quetzal
from quetzal.cli import bench, hil, paper, sim
from quetzal.cli.common import (UsageError, _count, _finite, _output_dir, _Parser, check_outputs, jsonable,
                                text_table, write_and_print)
from quetzal.cli.sim import _scenario_path

__all__ = ["main", "build_parser", "UsageError", "text_table", "jsonable", "check_outputs", "write_and_print"]


def _add_calibrate(sub) -> None:
    from quetzal.calib import cli_acc, cli_gyro, cli_latency, cli_motors

    p = sub.add_parser("calibrate", help="calibrate rate gyros and their delay (rate table), accelerometers "
                                         "(still positions) or motors and ESCs (thrust stand)",
                       description="The calibration lab: each subcommand fits a model to a log and writes JSON "
                                   "for the firmware (docs/calibration.md).")
    group = p.add_subparsers(dest="calibrate", metavar="WHAT", required=True, parser_class=_Parser)
    cli_gyro.register(group)
    cli_latency.register(group)
    cli_acc.register(group)
    cli_motors.register(group)


def _registered(module: str):
    """The adder of a command whose module registers itself (``register(subparsers)``), imported
    only when the parser is built."""

    def add(sub) -> None:
        import importlib

        importlib.import_module(module).register(sub)

    return add


_COMMANDS = (paper.register, sim.register, hil.register, _registered("quetzal.sitl.cli_sitl"),
             _add_calibrate, _registered("quetzal.calib.cli_noise"), _registered("quetzal.calib.cli_params"),
             bench.register,
             _registered("quetzal.gcs.cli_gcs"), _registered("quetzal.xbee.cli_xbee"),
             _registered("quetzal.log.cli_log"))


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="quetzal",
        description="Quetzal: an open software stack for home-built quadrotors. "
                    "Run `quetzal COMMAND --help` for a command's options.",
        epilog="Exit codes: 0 success, 1 failure, 2 bad input.")
    parser.add_argument("--version", action="version", version=f"quetzal {quetzal.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=_Parser)
    for add in _COMMANDS:
        add(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Runs the command line ``argv`` (default: sys.argv[1:]) and returns the exit code."""
    try:
        args = build_parser().parse_args(argv)
        return int(args.run(args) or 0)
    except UsageError as exc:
        print(f"{exc.prog}: error: {exc}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help and --version exit through argparse
        return exc.code if isinstance(exc.code, int) else 0
    except (ImportError, ValueError, RuntimeError) as exc:
        print(f"quetzal: error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:
        # The reader (e.g. `| head`) went away: not an error worth a traceback.
        sys.stdout = open(os.devnull, "w")
        return 0
    except KeyboardInterrupt:
        print("quetzal: interrupted", file=sys.stderr)
        return 130
