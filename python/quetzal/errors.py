"""The errors every layer may raise and only the command line reports.

A leaf module (python-control's ``exception.py`` is the model): it imports nothing of ours, so the
packages can raise these without importing ``quetzal.cli``, which catches them in ``main``.
"""

from __future__ import annotations

__all__ = ["UsageError"]


class UsageError(Exception):
    """Bad input: reported as one line on stderr with exit code 2."""

    def __init__(self, message: str, prog: str = "quetzal"):
        super().__init__(message)
        self.prog = prog
