"""The SITL's parameter store: a JSON file of ``{NAME: value}`` beside the run, read strictly, written atomically.

The firmware calls the store through ``QzParamStore`` (qz_params.h) by table index; the file
keeps names, so a parameter table that grows or reorders between versions still loads. Two forms
are read: what the SITL writes, ``{"format_version": 1, "kind": "quetzal_sitl_params", "params":
{NAME: value}}``, and the plain ``{NAME: value}`` a person writes by hand (docs/sitl.md).

Reading is strict because the file holds safety settings: ``"ARM_CHECKS": false`` must not read as
0 and turn the arming checks off. Each value must be a JSON number of the parameter's type, finite
and in the table's range (the checks of a PARAM_SET, qz_params_set); one that is not is named in a
one-line problem. ``strict=True`` (the SITL) turns any problem into :class:`ParamFileError`;
otherwise the problem is a warning and that parameter keeps its default. Names this firmware does
not have (a file from another version) are only warnings.

A crash mid-write leaves the previous file: the new set goes to a temporary file in the same
directory, is flushed to disk, and replaces the old one with one ``os.replace``; a temporary file
a SIGKILL left behind is removed at the next start.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
import struct
from pathlib import Path

from quetzal.core import ffi, lib
from quetzal.jsondoc import FLT_MAX, MAX_BYTES, JsonDocError, finite_number, read_document, show, show_name

__all__ = ["ParamFile", "ParamFileError", "param_table", "ParamTableEntry", "QUICK_START", "KIND"]

# Parameters for a quick start in tests and benches: the estimator converges in 0.5 s and finds the
# gyro bias after 0.3 s at rest, so the supervisor's arming checks pass about a second after boot
# (with the defaults, about 6 s: docs/safety.md).
QUICK_START = {"EST_TAU_ACC": 0.25, "EST_REST_TIME": 0.3, "EST_REST_TAU": 0.1}

KIND = "quetzal_sitl_params"
FORMAT_VERSION = 1
# 134 parameters take about 4 KiB; a file a thousand times that is not a parameter file, and
# reading it whole would only cost memory.
# The old store's mkstemp names (".params-" and 8 of [a-z0-9_]); no other writer makes them.
_LEGACY_TMP = re.compile(r"\.params-[a-z0-9_]{8}\.json")


class ParamFileError(ValueError):
    """A parameter file the SITL refuses to start with; the message is one line."""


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
    firmware settings) sit between the defaults and the saved file.

    The file is read once, here: ``problems`` lists what is wrong with it (one line each),
    ``warnings`` what the user should see at start. With ``strict`` a problem raises
    :class:`ParamFileError` naming the first and the count. ``save_error`` says why the last save
    failed (``None`` after a good one).
    """

    def __init__(self, path: str | os.PathLike | None, overlay: dict[str, float] | None = None,
                 strict: bool = False):
        self.path = Path(path) if path is not None else None
        self.table = param_table()
        self.overlay = dict(overlay or {})
        self.warnings: list[str] = []
        self.problems: list[str] = []
        self.saves = 0
        self.save_error: str | None = None
        self._saved: dict[str, float] = {}
        if self.path is not None:
            self._remove_stale_temporaries()
            self._read()
        if strict and self.problems:
            more = f" (and {len(self.problems) - 1} more)" if len(self.problems) > 1 else ""
            raise ParamFileError(f"parameter file {self.path}: {self.problems[0]}{more}")

    def saved(self) -> dict[str, float]:
        """The file's accepted values by name (each checked against the table)."""
        return dict(self._saved)

    def load_into(self, values, n: int) -> int:
        """Fills the C array (defaults, then overlay, then the file); returns the count set.

        A cffi callback: it must not raise (cffi would print a traceback and carry on).
        """
        try:
            merged = {**self.overlay, **self._saved}
            for e in self.table[:n]:
                value = merged.get(e.name, e.default)
                values[e.index] = float(value) if finite_number(value) else e.default
            return min(n, len(self.table))
        except Exception:  # noqa: BLE001 - the firmware's load reports a negative count as a failed store
            return -1

    def save_from(self, values, n: int) -> int:
        """Writes the set atomically; 0, or -1 (``save_error`` says why) without raising: a cffi callback."""
        if self.path is None:
            return 0
        try:
            doc = {"format_version": FORMAT_VERSION, "kind": KIND,
                   "params": {e.name: _plain(values[e.index], e.is_int) for e in self.table[:n]}}
            text = json.dumps(doc, indent=1, sort_keys=True, allow_nan=False) + "\n"
        except Exception as e:  # noqa: BLE001 - a NaN the firmware should never hold, or worse: still no traceback
            self.save_error = f"a value cannot be written ({e.__class__.__name__}: {str(e)[:80]})"
            return -1
        try:
            self._write(text.encode("utf-8"))
        except OSError as e:
            self.save_error = f"cannot write {self.path}: {e.strerror or e}"
            return -1
        except Exception as e:  # noqa: BLE001 - never a traceback out of a cffi callback
            self.save_error = f"cannot write {self.path}: {e.__class__.__name__}"
            return -1
        self.save_error = None
        self.saves += 1
        return 0

    # --- reading ---------------------------------------------------------------------------------

    def _problem(self, text: str) -> None:
        """The whole file is refused: nothing of it loads."""
        self.problems.append(text)
        self.warnings.append(f"{self.path}: {text}; using defaults")

    def _entry_problem(self, text: str) -> None:
        """One entry is refused: that parameter keeps its default, the rest of the file loads."""
        self.problems.append(text)
        self.warnings.append(f"{text}; default kept")

    def _read(self) -> None:
        doc = self._parse()
        if doc is None:
            return
        params = self._params_of(doc)
        if params is None:
            return
        known = {e.name: e for e in self.table}
        for name, value in params.items():
            e = known.get(name)
            if e is None:
                self.warnings.append(f"parameter {show_name(name)} is not in this firmware's table; ignored")
                continue
            why = _refusal(e, value)
            if why is None:
                self._saved[name] = float(value)
            else:
                self._entry_problem(f"{name} = {_short(value)}: {why}")

    def _parse(self):
        """The file's JSON, or None (nothing saved, or a problem recorded)."""
        try:
            st = os.stat(self.path)
        except (FileNotFoundError, NotADirectoryError):  # nothing saved (yet: a save will say why not)
            return None
        except OSError as e:
            self._problem(f"unreadable ({e.strerror or e})")
            return None
        if stat.S_ISDIR(st.st_mode):
            self._problem("unreadable (a directory, not a file)")
            return None
        if not stat.S_ISREG(st.st_mode):  # a FIFO or a device would block or never end
            self._problem("unreadable (not a regular file)")
            return None
        try:
            return read_document(self.path, MAX_BYTES)
        except JsonDocError as e:
            self._problem(f"unreadable ({e})")
            return None

    def _params_of(self, doc):
        """The {NAME: value} map of either form, or None with a problem recorded."""
        if not isinstance(doc, dict):
            self._problem(f"expected a JSON object, found {_kind_of(doc)}")
            return None
        if not ({"params", "kind", "format_version"} & doc.keys()):
            return doc  # the plain form: no parameter is called params, kind or format_version
        if "kind" in doc and doc["kind"] != KIND:
            self._problem(f"kind {_short(doc['kind'])} is not {KIND!r}"
                          + (" (a quetzal params document: upload it with quetzal gcs ... param load)"
                             if doc["kind"] == "firmware_params" else ""))
            return None
        version = doc.get("format_version", FORMAT_VERSION)
        if type(version) is not int or version != FORMAT_VERSION:
            self._problem(f"format_version {_short(version)} is not {FORMAT_VERSION} (a newer Quetzal's file?)")
            return None
        extra = sorted(set(doc) - {"params", "kind", "format_version"})
        if extra:
            self._problem(f"unexpected key {show_name(extra[0])} beside \"params\"")
            return None
        params = doc.get("params", {})
        if not isinstance(params, dict):
            self._problem(f"\"params\" must be an object of NAME: value, found {_kind_of(params)}")
            return None
        return params

    # --- writing ---------------------------------------------------------------------------------

    def _temporary_prefix(self) -> str:
        return f".{self.path.name}."

    def _remove_stale_temporaries(self) -> None:
        """Deletes the temporary files of saves that a kill interrupted: ours are
        ``.<name>.<pid>.tmp`` of a process that is gone, and the old store's ``.params-*.json``."""
        prefix = self._temporary_prefix()
        try:
            names = os.listdir(self.path.parent)
        except OSError:
            return
        for name in names:
            if name.startswith(prefix) and name.endswith(".tmp"):
                pid = name[len(prefix):-len(".tmp")]
                if not pid.isdigit() or _alive(int(pid)):
                    continue
            elif not _LEGACY_TMP.fullmatch(name):
                continue
            try:
                os.unlink(self.path.parent / name)
            except OSError:
                pass  # a read-only directory: the save will say so

    def _write(self, data: bytes) -> None:
        directory = self.path.parent
        directory.mkdir(parents=True, exist_ok=True)
        try:
            mode = stat.S_IMODE(os.stat(self.path).st_mode)
        except FileNotFoundError:
            mode = None  # a new file: 0o666 less the umask, as any other file the user makes
        tmp = directory / f"{self._temporary_prefix()}{os.getpid()}.tmp"
        try:
            os.unlink(tmp)  # our own, from a save that failed before it could clean up
        except FileNotFoundError:
            pass
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
        try:
            try:
                if mode is not None:
                    os.fchmod(fd, mode)
                view = memoryview(data)
                while view:
                    view = view[os.write(fd, view):]
                os.fsync(fd)
            finally:
                os.close(fd)
            os.replace(tmp, self.path)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise
        _fsync_directory(directory)


def _fsync_directory(directory: Path) -> None:
    """Makes the rename durable; a filesystem that cannot fsync a directory is not an error."""
    try:
        fd = os.open(directory, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)  # signal 0: only asks whether the process exists
    except (ProcessLookupError, OverflowError):
        return False
    except OSError:  # EPERM: another user's process, alive
        return True
    return True


def _refusal(e: ParamTableEntry, value) -> str | None:
    """Why the file's value cannot be this parameter's, or None: the checks of qz_params_set."""
    if isinstance(value, bool):
        return "a boolean, not a number"
    if not isinstance(value, (int, float)):
        return f"{_kind_of(value)}, not a number"
    if isinstance(value, float):
        if not math.isfinite(value):
            return "not a finite number"
        if e.is_int and not value.is_integer():
            return "not a whole number (an integer parameter)"
    # An integer parameter compares exactly (an int of 400 digits does not overflow); a float one as
    # the float32 the firmware will hold, so 0.001 meets a minimum of 0.001f as PARAM_SET's does.
    if not e.min <= (value if e.is_int else _f32(value)) <= e.max:
        return f"out of range [{_g(e.min, e.is_int)}, {_g(e.max, e.is_int)}]"
    return None


def _f32(value) -> float:
    """The value as the firmware's float holds it (the table's min/max are float32 too)."""
    if abs(value) > FLT_MAX:
        return math.copysign(math.inf, value)
    return struct.unpack("<f", struct.pack("<f", float(value)))[0]


def _g(x: float, is_int: bool) -> str:
    return str(int(x)) if is_int else f"{x:.9g}"


def _kind_of(value) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean",
            type(None): "null", int: "a number", float: "a number"}.get(type(value), type(value).__name__)


def _plain(value: float, is_int: bool):
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{value} is not finite")
    return int(value) if is_int else value


def _short(value) -> str:
    return show(value, 32)
