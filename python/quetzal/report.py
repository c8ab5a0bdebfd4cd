"""Results as text and JSON: aligned tables, JSON-ready values, and the end of a command that fits
a model (its document to a file and stdout, its figure to a file).

A leaf module: only the standard library and :mod:`quetzal.errors` are imported at the top (numpy
inside :func:`jsonable`), so both the packages (e.g. the calibration documents of quetzal.calib)
and the command line can use it.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path

from quetzal.errors import UsageError

__all__ = ["text_table", "jsonable", "write_and_print"]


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
