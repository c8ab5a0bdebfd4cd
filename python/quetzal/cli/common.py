"""What every ``quetzal`` subcommand shares: the one-line usage error, the parser class, the
argparse types, the output helpers and the checks on the files a command will write.

Only the standard library is imported here, so ``--help`` stays instant (numpy is imported inside
:func:`jsonable`).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import sys
import warnings
from pathlib import Path


class UsageError(Exception):
    """Bad input: reported as one line on stderr with exit code 2."""

    def __init__(self, message: str, prog: str = "quetzal"):
        super().__init__(message)
        self.prog = prog


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse would print the usage block too; one line is enough
        raise UsageError(f"{message} (see {self.prog} --help)", self.prog)


def text_table(headers: list[str], rows: list[list], indent: str = "  ") -> str:
    """Plain aligned columns: text left-aligned, numbers right-aligned."""
    cells = [[str(c) for c in r] for r in rows]
    widths = [max(len(h), *(len(r[i]) for r in cells)) if cells else len(h) for i, h in enumerate(headers)]
    numeric = [all(_is_number(r[i]) for r in cells) and bool(cells) for i in range(len(headers))]

    def line(values):
        parts = [v.rjust(w) if num else v.ljust(w) for v, w, num in zip(values, widths, numeric)]
        return (indent + "  ".join(parts)).rstrip()

    return "\n".join([line(headers), line(["-" * w for w in widths])] + [line(r) for r in cells])


def _is_number(text: str) -> bool:
    try:
        float(text.rstrip("%x"))
        return True
    except ValueError:
        return text in ("-", "")


def jsonable(obj, digits: int = 7):
    """Dataclasses, numpy arrays and floats as plain JSON values (floats to ``digits`` significant digits)."""
    import numpy as np

    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: jsonable(getattr(obj, f.name), digits) for f in dataclasses.fields(obj)}
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist(), digits)
    if isinstance(obj, dict):
        return {str(k): jsonable(v, digits) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v, digits) for v in obj]
    if isinstance(obj, (np.integer, int)) and not isinstance(obj, bool):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        value = float(obj)
        return float(f"{value:.{digits}g}") if math.isfinite(value) else None
    return obj


def _output_dir(text: str) -> Path:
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


@contextlib.contextmanager
def quiet_numerics():
    """numpy's floating-point warnings (overflow, invalid, divide) and RuntimeWarnings silenced for
    a fit: they would reach the user as lines of noise. The caller checks the results with
    :func:`require_finite` instead, which says what failed in one line."""
    import numpy as np

    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


def require_finite(fields: dict, what: str, prog: str = "quetzal") -> None:
    """Each value of ``fields`` ({name: number or array}, None skipped) must be finite; a UsageError
    naming the first that is not, e.g. "the fit gave kF = nan for motor 1"."""
    import numpy as np

    for name, value in fields.items():
        if value is None:
            continue
        arr = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(arr)):
            shown = f"{float(arr):g}" if arr.ndim == 0 else "a non-finite value"
            raise UsageError(f"{what}: {name} is {shown}; the data do not determine it (check the input's values)",
                             prog)


def write_and_print(doc: dict, figure, summary, *, out: str | None, plot: str | None, as_json: bool,
                    prog: str) -> int:
    """The end of a command that fits a model: ``doc`` (its JSON document) to ``out`` and
    ``figure()`` (a matplotlib Figure, drawn only when asked for) to ``plot``, then ``doc`` or
    ``summary()`` (text) on stdout. The list of files written goes to stderr under --json, so
    that stdout stays one JSON document. A file that cannot be written is a UsageError (one line)."""
    written = []
    writers = ((out, lambda path: path.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")),
               (plot, lambda path: figure().savefig(path, dpi=110)))
    for target, write in writers:
        if not target:
            continue
        try:
            write(Path(target))
        except OSError as exc:
            raise UsageError(f"cannot write {str(target)!r}: {exc.strerror or exc}", prog) from None
        written.append(target)
    print(json.dumps(doc, indent=1) if as_json else summary())
    if written:
        print("wrote " + ", ".join(written), file=sys.stderr if as_json else sys.stdout)
    return 0


def _finite(kind: str, low: float, high: float):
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


def _count(low: int, high: int):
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
