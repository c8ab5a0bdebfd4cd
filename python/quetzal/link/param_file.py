"""A parameter file to upload: a flat ``{"NAME": value}`` map, the SITL's parameter file
(``{"params": {"NAME": value}}``, kind 'quetzal_sitl_params'), or a ``quetzal params`` document.

Every value must be a JSON number, finite and within float range: a boolean is not one (``"ARM_CHECKS":
false`` is not 0), and a name given twice is refused rather than the last one winning. Ranges and
whole numbers are the vehicle's to check (it may run another firmware version than this core); its
refusal comes back as a :class:`ParamError` from the upload.

A ``quetzal params`` document (kind 'firmware_params') holds settings by their path, e.g.
``firmware.gyro.cal_matrix[0][1]``; the firmware's parameter table (qz_params.c, read from the
compiled core) names the parameter each path sets. A path the table does not know is an error,
not a silent skip: a calibration uploaded in part (a bias without its ADC chain) is worse than none.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from quetzal.jsondoc import MAX_BYTES, JsonDocError, finite_number, read_document, show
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
    """The C core's parameter table (qz_params_count / qz_params_info).

    Returns
    -------
    list of TableEntry
        One entry per firmware parameter: name, path in the settings, unit, integer or not, range and default.

    Raises
    ------
    ParamError
        When the built core has no parameter table or an entry cannot be read.
    """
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


SITL_KIND = "quetzal_sitl_params"


def _why(value) -> str:
    if isinstance(value, bool):
        return "is a boolean, not a number"
    if isinstance(value, int):
        return "is out of float range"
    return "is not a finite number"


def document_paths(firmware: dict) -> dict[str, float]:
    """{'gyro': {'cal_bias': [1, 2, 3]}} -> {'gyro.cal_bias[0]': 1, ...}.

    Parameters
    ----------
    firmware : dict
        Firmware sections, nested dicts and lists of numbers.

    Returns
    -------
    dict of str to float
        Settings path ('gyro.cal_bias[0]') -> value, in the units of the firmware's settings.

    Raises
    ------
    ParamError
        When a leaf is not a finite number.
    """
    out: dict[str, float] = {}

    def walk(prefix: str, value) -> None:
        if isinstance(value, dict):
            for key, v in value.items():
                walk(f"{prefix}.{key}" if prefix else str(key), v)
        elif isinstance(value, (list, tuple)):
            for i, v in enumerate(value):
                walk(f"{prefix}[{i}]", v)
        elif finite_number(value):
            out[prefix] = float(value)
        else:
            raise ParamError(f"{prefix} = {show(value)} {_why(value)}")

    walk("", firmware)
    return out


def values_from_document(doc, what: str = "params", table: list[TableEntry] | None = None) -> dict[str, float]:
    """The {NAME: value} to set, from either file form; :class:`ParamError` naming what is wrong.

    Parameters
    ----------
    doc : object
        A parsed JSON document: a ``quetzal params`` document (kind "firmware_params"), a SITL
        parameter file, or a {NAME: value} map.
    what : str, optional
        What the document is (its file name), for error messages.
    table : list of TableEntry or None, optional
        The firmware's parameter table; read from the core when None and needed.

    Returns
    -------
    dict of str to float
        Parameter NAME (1-16 ASCII characters) -> value, in the parameter's unit.

    Raises
    ------
    ParamError
        Naming the first thing wrong.
    """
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
    if isinstance(doc, dict) and (doc.get("kind") == SITL_KIND or set(doc) == {"params"}):
        doc = _sitl_params(doc, what)
    if not isinstance(doc, dict) or not doc:
        raise ParamError(f"{what}: expected a {{\"NAME\": value}} map, a SITL parameter file "
                         "or a quetzal params document")
    for name, value in doc.items():
        if not 1 <= len(name) <= 16 or not name.isascii() or not name.isprintable():
            raise ParamError(f"{what}: {show(name)} is not a parameter name (1-16 ASCII characters)")
        if not finite_number(value):
            raise ParamError(f"{what}: {name} = {show(value)} {_why(value)}")
    return {name: float(value) for name, value in doc.items()}


def _sitl_params(doc: dict, what: str):
    """The {NAME: value} of the SITL's own file (sitl/params_file.py writes it)."""
    version = doc.get("format_version", 1)
    if type(version) is not int or version != 1:
        raise ParamError(f"{what}: format_version {show(version)} of a SITL parameter file is not 1")
    extra = sorted(set(doc) - {"params", "kind", "format_version"})
    if extra:
        raise ParamError(f"{what}: unexpected key {show(extra[0])} beside \"params\"")
    params = doc.get("params")
    if not isinstance(params, dict):
        raise ParamError(f"{what}: \"params\" must be an object of NAME: value")
    return params


def read_param_file(path: str | Path, table: list[TableEntry] | None = None) -> dict[str, float]:
    """The {NAME: value} to upload from a file; :class:`ParamError` (one line) for anything wrong.

    Parameters
    ----------
    path : str or pathlib.Path
        A JSON file in one of the forms :func:`values_from_document` takes, at most MAX_BYTES long.
    table : list of TableEntry or None, optional
        The firmware's parameter table; read from the core when None and needed.

    Returns
    -------
    dict of str to float
        Parameter NAME -> value.

    Raises
    ------
    ParamError
        When the file cannot be read or is not a parameter file.
    """
    try:
        doc = read_document(path, MAX_BYTES)
    except JsonDocError as exc:
        raise ParamError(f"{path}: {exc}") from None
    return values_from_document(doc, str(path), table)
