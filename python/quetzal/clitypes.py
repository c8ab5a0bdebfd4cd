"""The argparse pieces every ``quetzal`` subcommand uses: the parser class whose errors are one
line, and the types that bound a number to its physical range.

Only the standard library and :mod:`quetzal.errors` are imported, so ``--help`` stays instant.
"""

from __future__ import annotations

import argparse
import math

from quetzal.errors import UsageError

__all__ = ["Parser", "finite", "count"]


class Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse would print the usage block too; one line is enough
        raise UsageError(f"{message} (see {self.prog} --help)", self.prog)


def finite(kind: str, low: float, high: float):
    """An argparse type: a float in [low, high]."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not (math.isfinite(value) and low <= value <= high):
            raise argparse.ArgumentTypeError(f"{kind} must be in [{low:g}, {high:g}], got {text}")
        return value

    return parse


def count(low: int, high: int):
    """An argparse type: a whole number in [low, high]."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be in [{low}, {high}], got {text}")
        return value

    return parse
