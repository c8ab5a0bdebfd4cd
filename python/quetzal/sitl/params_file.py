"""The SITL's parameter store: a JSON file of ``{NAME: value}`` beside the run, written atomically.

The firmware calls the store through ``QzParamStore`` (qz_params.h) by table index; the file
keeps names, so a parameter table that grows or reorders between versions still loads. A crash
mid-write leaves the previous file: the new set goes to a temporary file in the same directory,
is flushed to disk, and replaces the old one with one ``os.replace``.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

from quetzal.core import ffi, lib

__all__ = ["ParamFile", "param_table", "ParamTableEntry", "QUICK_START"]

# Parameters for a quick start in tests and benches: the estimator converges in 0.5 s and finds the
# gyro bias after 0.3 s at rest, so the supervisor's arming checks pass about a second after boot
# (with the defaults, about 6 s: docs/safety.md).
QUICK_START = {"EST_TAU_ACC": 0.25, "EST_REST_TIME": 0.3, "EST_REST_TAU": 0.1}


class ParamTableEntry:
    __slots__ = ("index", "name", "path", "unit", "is_int", "min", "max", "default")

    def __init__(self, index, info):
        self.index = index
        self.name = ffi.string(info.name).decode()
        self.path = ffi.string(info.path).decode()
        self.unit = ffi.string(info.unit).decode()
        self.is_int = info.type == lib.QZ_PARAM_INT32
        self.min, self.max, self.default = float(info.min_value), float(info.max_value), float(info.default_value)


def param_table() -> list[ParamTableEntry]:
    """The firmware's parameter table, in index order."""
    info = ffi.new("QzParamInfo *")
    out = []
    for i in range(lib.qz_params_count()):
        if lib.qz_params_info(i, info) != lib.QZ_OK:
            raise RuntimeError(f"qz_params_info({i}) failed")
        out.append(ParamTableEntry(i, info))
    return out


class ParamFile:
    """Loads and saves the firmware's parameters by name; ``overlay`` values (e.g. a scenario's
    firmware settings) sit between the defaults and the saved file."""

    def __init__(self, path: str | os.PathLike | None, overlay: dict[str, float] | None = None):
        self.path = Path(path) if path is not None else None
        self.table = param_table()
        self.overlay = dict(overlay or {})
        self.warnings: list[str] = []
        self.saves = 0

    def saved(self) -> dict[str, float]:
        if self.path is None or not self.path.exists():
            return {}
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as e:
            self.warnings.append(f"{self.path}: unreadable parameter file ({e}); using defaults")
            return {}
        if not isinstance(data, dict) or not isinstance(data.get("params", {}), dict):
            self.warnings.append(f"{self.path}: not a parameter file; using defaults")
            return {}
        return {str(k): v for k, v in data.get("params", {}).items()}

    def load_into(self, values, n: int) -> int:
        """Fills the C array (defaults, then overlay, then the file); returns the count set."""
        merged = {**self.overlay, **self.saved()}
        known = {e.name: e for e in self.table}
        for name in sorted(set(merged) - set(known)):
            self.warnings.append(f"parameter {name} is not in this firmware's table; ignored")
        for e in self.table[:n]:
            value = merged.get(e.name, e.default)
            values[e.index] = float(value) if isinstance(value, (int, float)) and math.isfinite(value) else e.default
        return min(n, len(self.table))

    def save_from(self, values, n: int) -> int:
        if self.path is None:
            return 0
        doc = {"format_version": 1, "kind": "quetzal_sitl_params",
               "params": {e.name: _plain(values[e.index], e.is_int) for e in self.table[:n]}}
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".params-", suffix=".json", dir=self.path.parent)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(doc, f, indent=1, sort_keys=True)
                f.write("\n")
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.path)
        except OSError:
            Path(tmp).unlink(missing_ok=True)
            return -1
        self.saves += 1
        return 0


def _plain(value: float, is_int: bool):
    return int(value) if is_int else float(value)
