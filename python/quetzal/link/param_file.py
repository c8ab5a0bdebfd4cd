"""A parameter file to upload: a flat ``{"NAME": value}`` map, or a ``quetzal params`` document.

A ``quetzal params`` document (kind 'firmware_params') holds settings by their path, e.g.
``firmware.gyro.cal_matrix[0][1]``; the firmware's parameter table (qz_params.c, read from the
compiled core) names the parameter each path sets. A path the table does not know is an error,
not a silent skip: a calibration uploaded in part (a bias without its ADC chain) is worse than none.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from quetzal.link.errors import ParamError

__all__ = ["TableEntry", "firmware_table", "document_paths", "values_from_document", "read_param_file"]


@dataclass(frozen=True)
class TableEntry:
    name: str
    path: str
    unit: str
    is_integer: bool
    min_value: float
    max_value: float
    default_value: float


def firmware_table() -> list[TableEntry]:
    """The C core's parameter table (qz_params_count / qz_params_info)."""
    from quetzal.core import ffi, lib

    if not hasattr(lib, "qz_params_count"):
        raise ParamError("this build of the core has no parameter table (qz_params_count); rebuild with make venv")
    info = ffi.new("QzParamInfo *")
    entries = []
    for i in range(lib.qz_params_count()):
        if lib.qz_params_info(i, info) != lib.QZ_OK:
            raise ParamError(f"qz_params_info({i}) failed")
        text = lambda p: ffi.string(p).decode() if p != ffi.NULL else ""  # noqa: E731
        entries.append(TableEntry(text(info.name), text(info.path), text(info.unit),
                                  info.type == lib.QZ_PARAM_INT32, float(info.min_value),
                                  float(info.max_value), float(info.default_value)))
    return entries


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def document_paths(firmware: dict) -> dict[str, float]:
    """{'gyro': {'cal_bias': [1, 2, 3]}} -> {'gyro.cal_bias[0]': 1, ...}."""
    out: dict[str, float] = {}

    def walk(prefix: str, value) -> None:
        if isinstance(value, dict):
            for key, v in value.items():
                walk(f"{prefix}.{key}" if prefix else str(key), v)
        elif isinstance(value, (list, tuple)):
            for i, v in enumerate(value):
                walk(f"{prefix}[{i}]", v)
        elif _number(value):
            out[prefix] = float(value)
        else:
            raise ParamError(f"{prefix}: {value!r:.40} is not a finite number")

    walk("", firmware)
    return out


def values_from_document(doc, what: str = "params", table: list[TableEntry] | None = None) -> dict[str, float]:
    """The {NAME: value} to set, from either file form; :class:`ParamError` naming what is wrong."""
    if isinstance(doc, dict) and doc.get("kind") == "firmware_params":
        from quetzal.calib.params import ParamsError, firmware_sections

        try:
            sections = firmware_sections(doc, what)
        except ParamsError as exc:
            raise ParamError(str(exc)) from None
        by_path = {e.path: e.name for e in (table if table is not None else firmware_table())}
        paths = document_paths(sections)
        unknown = [p for p in paths if p not in by_path]
        if unknown:
            raise ParamError(f"{what}: {unknown[0]} has no firmware parameter"
                             + (f" (and {len(unknown) - 1} more)" if len(unknown) > 1 else ""))
        return {by_path[p]: v for p, v in paths.items()}
    if not isinstance(doc, dict) or not doc:
        raise ParamError(f"{what}: expected a {{\"NAME\": value}} map or a quetzal params document")
    for name, value in doc.items():
        if not 1 <= len(name) <= 16 or not name.isascii():
            raise ParamError(f"{what}: {name!r} is not a parameter name (1-16 ASCII characters)")
        if not _number(value):
            raise ParamError(f"{what}: {name} = {value!r:.40} is not a finite number")
    return {name: float(value) for name, value in doc.items()}


def read_param_file(path: str | Path, table: list[TableEntry] | None = None) -> dict[str, float]:
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise ParamError(f"cannot read {str(path)!r}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise ParamError(f"{path}: not a text file") from None
    except json.JSONDecodeError as exc:
        raise ParamError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    return values_from_document(doc, str(path), table)
