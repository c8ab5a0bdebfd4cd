"""The files a command will write, checked before any work: new (or --force given), in a folder
that exists, a plot format matplotlib can write, a directory that can be made; and a name read
from an input made one harmless path component.

A leaf module: the standard library and :mod:`quetzal.errors` at the top (matplotlib inside
:func:`check_plot`), so ``--help`` stays instant.
"""

from __future__ import annotations

from pathlib import Path

from quetzal.errors import UsageError

__all__ = ["output_dir", "check_outputs", "check_plot", "planned_dir", "make_dir", "file_name"]


def output_dir(text: str) -> Path:
    """An output directory, created at once (a UsageError, one line, if it cannot be)."""
    path = Path(text)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot use {text!r} as the output directory: {exc.strerror or exc}") from None
    return path


def check_outputs(*targets, force: bool, prog: str = "quetzal") -> None:
    """Output files a command will write: each (None: not asked for) must be new, or --force given,
    and its folder must exist; UsageError (one line) otherwise, before any work is done."""
    for target in targets:
        if not target:
            continue
        path = Path(target)
        if path.is_dir():
            raise UsageError(f"cannot write {str(target)!r}: it is a directory", prog)
        if path.exists() and not force:
            raise UsageError(f"{target} exists (use --force to overwrite it)", prog)
        if not path.resolve().parent.is_dir():
            raise UsageError(f"cannot write {str(target)!r}: its folder does not exist", prog)


def check_plot(target, prog: str = "quetzal") -> None:
    """A figure file (None: not asked for) must have an extension matplotlib can write; a UsageError
    before any work otherwise (savefig would raise after it)."""
    if not target:
        return
    from matplotlib.backend_bases import FigureCanvasBase

    formats = FigureCanvasBase.get_supported_filetypes()
    suffix = Path(target).suffix
    if suffix[1:].lower() not in formats:
        what = f"as {suffix!r}" if suffix else f"to {str(target)!r} without an extension"
        raise UsageError(f"cannot write a plot {what}: use one of " + ", ".join(f".{f}" for f in sorted(formats)),
                         prog)


def planned_dir(text: str, names, *, force: bool, prog: str = "quetzal") -> Path:
    """An output directory and the ``names`` a command will write in it, checked before any work
    and without creating anything: the directory must be one (or creatable: no file on its path)
    and each file new, or --force given. :func:`make_dir` creates it when the work is done."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise UsageError(f"cannot use {text!r} as the output directory: it is a file", prog)
    for parent in path.resolve().parents:
        if parent.exists():
            if not parent.is_dir():
                raise UsageError(f"cannot use {text!r} as the output directory: {str(parent)!r} is a file", prog)
            break
    existing = [n for n in names if (path / n).exists()]
    if existing and not force:
        raise UsageError(f"{path / existing[0]} exists (use --force to overwrite the files in {text})", prog)
    return path


def make_dir(path: Path, prog: str = "quetzal") -> Path:
    """Creates an output directory checked by :func:`planned_dir` (a UsageError if that fails)."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot use {str(path)!r} as the output directory: {exc.strerror or exc}", prog) from None
    return path


def file_name(text: str, fallback: str = "unnamed") -> str:
    """A name read from inside an input (a scenario's name) made one harmless path component, so a
    default output folder built from it stays inside the folder it is put in: anything but letters,
    digits, '.', '-' and '_' becomes '_', and leading dots are dropped ('..' is not a name)."""
    import re

    name = re.sub(r"[^A-Za-z0-9._-]", "_", text).lstrip(".")
    return name or fallback
