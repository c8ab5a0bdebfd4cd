"""``quetzal calibrate WHAT``: the calibration lab's group of commands, one module each
(calibrate_gyro, calibrate_latency, calibrate_acc, calibrate_motors), in that order in --help."""

from __future__ import annotations

from quetzal.cli import calibrate_acc, calibrate_gyro, calibrate_latency, calibrate_motors
from quetzal.clitypes import Parser

WHATS = (calibrate_gyro, calibrate_latency, calibrate_acc, calibrate_motors)


def register(sub) -> None:
    """Adds the ``calibrate`` group to ``sub`` (quetzal's top level), and its commands to it."""
    p = sub.add_parser("calibrate", help="calibrate rate gyros and their delay (rate table), accelerometers "
                                         "(still positions) or motors and ESCs (thrust stand)",
                       description="The calibration lab: each subcommand fits a model to a log and writes JSON "
                                   "for the firmware (docs/calibration.md).")
    group = p.add_subparsers(dest="calibrate", metavar="WHAT", required=True, parser_class=Parser)
    for command in WHATS:
        command.register(group)
