"""A JSON document read from a file strictly, and JSON values shown on one line.

The SITL's parameter store and the ground station's ``param load`` both read files a user wrote
by hand: a duplicated key, a non-UTF-8 byte, 100,000 nested ``[`` or a 5,000-digit number must be
one clear line, never a traceback, and a value quoted back must stay short. A leaf module: the
standard library only.
"""

from __future__ import annotations

import json
import math

__all__ = ["JsonDocError", "read_document", "show", "show_name", "finite_number", "FLT_MAX", "MAX_BYTES"]

MAX_BYTES = 4 * 1024 * 1024  # a parameter file is kilobytes; anything this big is something else
FLT_MAX = 3.4028234663852886e38  # the largest C float: the firmware holds every parameter as one


class JsonDocError(ValueError):
    """Why a file is no JSON document, in a few words (the caller names the file)."""


class _Duplicate(ValueError):
    pass


def _no_duplicates(pairs):
    # json keeps the last of two equal keys; a file that sets ARM_CHECKS twice is ambiguous.
    out = {}
    for key, value in pairs:
        if key in out:
            raise _Duplicate(key)
        out[key] = value
    return out


def read_document(path, max_bytes: int = MAX_BYTES):
    """The JSON value in the file at ``path``.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    max_bytes : int, optional
        Longer files are refused unread.

    Returns
    -------
    object
        The decoded value (dict, list, str, int, float, bool or None).

    Raises
    ------
    JsonDocError
        The file cannot be read, is too long, is not UTF-8, is not JSON, repeats a key, nests too
        deeply or holds a number with thousands of digits; the message says which.
    """
    try:
        with open(path, "rb") as f:
            raw = f.read(max_bytes + 1)
    except OSError as e:
        raise JsonDocError(f"cannot read it ({e.strerror or e})") from None
    if len(raw) > max_bytes:
        raise JsonDocError(f"larger than {max_bytes // (1024 * 1024)} MiB") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise JsonDocError(f"not a text file (not UTF-8 at byte {e.start})") from None
    try:
        return json.loads(text, object_pairs_hook=_no_duplicates)
    except _Duplicate as e:
        raise JsonDocError(f"{show_name(e.args[0])} appears twice") from None
    except json.JSONDecodeError as e:
        raise JsonDocError(f"not valid JSON ({e.msg} at line {e.lineno} column {e.colno})") from None
    except RecursionError:
        raise JsonDocError("JSON nested too deeply") from None
    except ValueError:  # Python's limit on integer literals (4300 digits)
        raise JsonDocError("a number with thousands of digits") from None


def show(value, width: int = 40) -> str:
    """``value`` as JSON on one line, cut to ``width`` characters (a 400-digit integer is named by
    its length, not printed).

    Parameters
    ----------
    value : object
        A decoded JSON value.
    width : int, optional
        The longest text returned.

    Returns
    -------
    str
        The text.
    """
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 64:
        return f"a {len(str(abs(value)))}-digit integer"
    try:
        text = json.dumps(value, allow_nan=True)
    except (TypeError, ValueError, RecursionError):
        text = type(value).__name__
    return text if len(text) <= width else text[:width - 3] + "..."


def show_name(name: str) -> str:
    """A name from a file, as it is when short and printable, else JSON-escaped and cut.

    Parameters
    ----------
    name : str
        A key of the document.

    Returns
    -------
    str
        One line.
    """
    return name if name.isascii() and name.isprintable() and len(name) <= 40 else show(name)


def finite_number(value) -> bool:
    """A JSON number the firmware can hold: a float that is finite, or an int within the C float's
    range (compared exactly: math.isfinite overflows on 400 digits). Booleans are no numbers.

    Parameters
    ----------
    value : object
        A decoded JSON value.

    Returns
    -------
    bool
        Whether it is such a number.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    return abs(value) <= FLT_MAX if isinstance(value, int) else math.isfinite(value)
