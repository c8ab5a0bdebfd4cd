"""The ``quetzal`` command.

Each subcommand is a module of this package with a ``register(subparsers)`` that adds its parser
and sets ``run`` to a function taking the parsed arguments and returning an exit code;
:data:`COMMANDS` below is the one list of them, in the order of ``quetzal --help``
(``calibrate`` is a group whose own list is in calibrate.py). Adding a subcommand means adding
its module here. The modules import only the standard library and the leaf helpers
(quetzal.errors, quetzal.clitypes, quetzal.outputs, quetzal.report, quetzal.numerics) at the
top; heavy modules (numpy, matplotlib, the compiled core) are imported inside the ``run``
functions, so ``--help`` is instant and works before the core is built.

This package is the top layer: it imports the others, and none of them imports it
(python/tests/test_import_layers.py checks both, and that there is no import cycle).

Exit codes: 0 success, 1 the work failed, 2 bad input (one line on stderr).
"""

from __future__ import annotations

import argparse
import os
import sys

import quetzal
from quetzal.cli import bench, calibrate, gcs, hil, log, noise, paper, params, sim, sitl, xbee
from quetzal.clitypes import Parser
from quetzal.errors import UsageError

__all__ = ["main", "build_parser", "COMMANDS"]

COMMANDS = (paper, sim, hil, sitl, calibrate, noise, params, bench, gcs, xbee, log)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="quetzal",
        description="Quetzal: an open software stack for home-built quadrotors. "
                    "Run `quetzal COMMAND --help` for a command's options.",
        epilog="Exit codes: 0 success, 1 failure, 2 bad input.")
    parser.add_argument("--version", action="version", version=f"quetzal {quetzal.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=Parser)
    for command in COMMANDS:
        command.register(sub)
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
