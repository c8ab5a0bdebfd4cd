"""What a scenario file may hold: every key, its shape, unit (in the name) and range.

Keys are the C field names of sim/include/qzsim/*.h and the firmware settings,
so a value in a file lands in the field of the same name. Fields in rad or
rad/s also accept a ``_deg`` or ``_dps`` alias (``roll_limit_deg``), converted
here. A per-axis or per-motor array also accepts one number for all of them.

This module is pure Python (no compiled core), so a file can be checked
before anything is built; :mod:`quetzal.sim.structs` copies the checked
values into the C structs, whose own init functions then check the rest.
"""

from __future__ import annotations

import difflib
import math
import struct
from dataclasses import dataclass, field

INF = math.inf
DEG = math.pi / 180.0


class ScenarioError(ValueError):
    """A bad scenario: ``str()`` is one line naming the file, the key and the problem.

    Parameters
    ----------
    source : str
        Where the value came from: the file's path, "environment", the command line's overrides...
    key : str
        The dotted key, e.g. "scenario.duration_s".
    problem : str
        What is wrong with it; its whitespace (newlines included) is collapsed to single spaces.
    """

    def __init__(self, source: str, key: str, problem: str):
        self.source, self.key, self.problem = source, key, " ".join(str(problem).split())
        super().__init__(f"{source}: {key}: {self.problem}")


class Bad(Exception):
    """Raised by the checkers below; the parser adds the file name and re-raises ScenarioError.

    Parameters
    ----------
    key : str
        The dotted key, e.g. "mount.table_axis_body".
    problem : str
        What is wrong with its value.
    """

    def __init__(self, key: str, problem: str):
        super().__init__(key, problem)
        self.key, self.problem = key, problem


@dataclass(frozen=True)
class Key:
    """One key: ``shape`` () for a number, (n,) for an array, (3, 3) for a matrix.

    The value must lie in [low, high] (``low_open``: strictly above low); ``float32``: compared as
    the C float it becomes, as the firmware's own checks compare it (bounds from its parameter
    table). ``choices`` maps accepted strings to the stored value instead; ``refused`` is the
    reason a C field cannot be set from a file.
    """

    name: str
    shape: tuple = ()
    low: float = -INF
    high: float = INF
    low_open: bool = False
    integer: bool = False
    choices: dict = field(default_factory=dict)
    refused: str = ""
    float32: bool = False


def real(name, shape=()):
    """A key taking any finite real number (no bounds).

    Parameters
    ----------
    name : str
        The C field name, with its unit in it (``rate_hz``, ``roll_limit_rad``).
    shape : tuple of int, optional
        () for a number, (n,) for a per-axis or per-motor array, (3, 3) for a matrix.

    Returns
    -------
    Key
        The key, with bounds (-inf, inf).
    """
    return Key(name, shape)


def positive(name, shape=(), high=INF):
    """A key taking numbers strictly above 0, up to ``high``.

    Parameters
    ----------
    name : str
        The C field name, with its unit in it.
    shape : tuple of int, optional
        () for a number, (n,) for an array, (3, 3) for a matrix.
    high : float, optional
        Largest value taken, in the key's unit; no bound by default.

    Returns
    -------
    Key
        The key, with bounds (0, high].
    """
    return Key(name, shape, 0.0, high, low_open=True)


def nonneg(name, shape=(), high=INF):
    """A key taking numbers in [0, ``high``].

    Parameters
    ----------
    name : str
        The C field name, with its unit in it.
    shape : tuple of int, optional
        () for a number, (n,) for an array, (3, 3) for a matrix.
    high : float, optional
        Largest value taken, in the key's unit; no bound by default.

    Returns
    -------
    Key
        The key, with bounds [0, high].
    """
    return Key(name, shape, 0.0, high)


def fraction(name, shape=()):
    """A key taking numbers in [0, 1] (a dimensionless fraction).

    Parameters
    ----------
    name : str
        The C field name.
    shape : tuple of int, optional
        () for a number, (n,) for an array, (3, 3) for a matrix.

    Returns
    -------
    Key
        The key, with bounds [0, 1].
    """
    return Key(name, shape, 0.0, 1.0)


def integer(name, low, high):
    """A key taking whole numbers in [``low``, ``high``].

    Parameters
    ----------
    name : str
        The C field name.
    low, high : int
        Smallest and largest value taken, inclusive.

    Returns
    -------
    Key
        The key, stored as a Python int.
    """
    return Key(name, (), low, high, integer=True)


def choice(name, **choices):
    """A key taking one of a few strings, each stored as its own value.

    Parameters
    ----------
    name : str
        The C field name.
    **choices
        Accepted string -> the value stored in the C field (usually an enum constant).

    Returns
    -------
    Key
        The key, with ``choices`` set.
    """
    return Key(name, choices=choices)


def refused(name, reason):
    """A key that a scenario file may not set; giving it is an error.

    Parameters
    ----------
    name : str
        The C field name.
    reason : str
        Why it cannot be set from a file, the error's text.

    Returns
    -------
    Key
        The key, with ``refused`` set.
    """
    return Key(name, refused=reason)


def table(*keys: Key) -> dict[str, Key]:
    """The keys of one scenario table, by name.

    Parameters
    ----------
    *keys : Key
        The table's keys.

    Returns
    -------
    dict of str to Key
        C name -> key, in the order given.
    """
    return {k.name: k for k in keys}


def describe(value) -> str:
    """A TOML value's type in words, for error messages.

    Parameters
    ----------
    value : object
        A value parsed from TOML (bool, str, list, dict, int, float, ...).

    Returns
    -------
    str
        "a boolean", "the string 'x'", "an array of 3", "a table", the number's repr, or "a <type>".
    """
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, str):
        return f"the string {value!r}"
    if isinstance(value, list):
        return f"an array of {len(value)}"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, (int, float)):
        return repr(value)
    return f"a {type(value).__name__}"


def _range_text(k: Key) -> str:
    fmt = (lambda x: str(int(x))) if k.integer else (lambda x: f"{x:g}")
    low, high = fmt(k.low) if k.low != -INF else "", fmt(k.high) if k.high != INF else ""
    if k.high == INF:
        return f"> {low}" if k.low_open else f">= {low}"
    if k.low == -INF:
        return f"<= {high}"
    return f"in {'(' if k.low_open else '['}{low}, {high}]"


def _as_float32(x: float) -> float:
    """x rounded to the nearest C float (beyond its range: an infinity of x's sign)."""
    try:
        return struct.unpack("f", struct.pack("f", x))[0]
    except OverflowError:
        return math.copysign(INF, x)


def number(k: Key, value, where: str, scale: float = 1.0):
    """One checked number (int for integer keys), multiplied by ``scale`` (an alias's unit).

    Parameters
    ----------
    k : Key
        The key the number is for: its bounds (in SI, the unit of its C name) and whether it is an integer.
    value : object
        The value as the file gives it; must be an int or float (not a bool), finite.
    where : str
        The key's dotted path in the file, for the error message.
    scale : float, optional
        Factor from the file's unit to the key's (pi/180 for a ``_deg`` or ``_dps`` alias), 1 otherwise.

    Returns
    -------
    int or float
        ``value * scale``, checked against [k.low, k.high] (as a C float for float32 keys).

    Raises
    ------
    Bad
        When the value is not a number, not whole for an integer key, not finite, or out of range.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise Bad(where, f"must be a number, got {describe(value)}")
    if k.integer:
        if not isinstance(value, int):
            raise Bad(where, f"must be a whole number, got {value!r}")
    elif not math.isfinite(value):
        raise Bad(where, f"must be finite, got {value!r}")
    x = value * scale if scale != 1.0 else value
    xc = _as_float32(x) if k.float32 and not k.integer else x
    if xc < k.low or xc > k.high or (k.low_open and xc == k.low):
        unit = f" as {k.name} (here {x:g})" if scale != 1.0 else ""
        raise Bad(where, f"must be {_range_text(k)}{unit}, got {value!r}")
    return int(x) if k.integer else float(x)


def value_of(k: Key, value, where: str, scale: float = 1.0):
    """A checked value of key ``k``: a number, a tuple, or a tuple of tuples.

    Parameters
    ----------
    k : Key
        The key: its shape, bounds (in the unit of its C name), choices or refusal.
    value : object
        The value as the file gives it: a number, a string for a choice key, an array (list) of
        shape ``k.shape``, or one number for every entry of a 1-D key.
    where : str
        The key's dotted path in the file, for the error message.
    scale : float, optional
        Factor from the file's unit to the key's (pi/180 for a ``_deg`` or ``_dps`` alias), 1 otherwise.

    Returns
    -------
    int, float, object or tuple
        A checked number for shape (); a tuple of n numbers for shape (n,); a tuple of tuples for
        (n, m); the stored value of a choice key.

    Raises
    ------
    Bad
        When the key is refused or the value has the wrong type, shape or range.
    """
    if k.refused:
        raise Bad(where, k.refused)
    if k.choices:
        if not isinstance(value, str) or value not in k.choices:
            raise Bad(where, f"must be one of {', '.join(map(repr, k.choices))}, got {describe(value)}")
        return k.choices[value]
    if not k.shape:
        return number(k, value, where, scale)
    n = k.shape[0]
    if not isinstance(value, list):
        if len(k.shape) == 1 and not isinstance(value, (dict, str)):
            return (number(k, value, where, scale),) * n  # one number for every axis or motor
        raise Bad(where, f"must be an array of {n}" + (" arrays" if len(k.shape) > 1 else "")
                  + f", got {describe(value)}")
    if len(value) != n:
        raise Bad(where, f"must have {n} entries, got {len(value)}")
    if len(k.shape) == 1:
        return tuple(number(k, v, f"{where}[{i}]", scale) for i, v in enumerate(value))
    inner = Key(k.name, k.shape[1:], k.low, k.high, k.low_open, k.integer, float32=k.float32)
    return tuple(value_of(inner, v, f"{where}[{i}]", scale) for i, v in enumerate(value))


def aliases(keys: dict[str, Key]) -> dict[str, tuple[str, float]]:
    """Alias name -> (C name, factor to SI): x_rad <- x_deg, x_rad_s <- x_dps.

    Parameters
    ----------
    keys : dict of str to Key
        A table's keys by C name.

    Returns
    -------
    dict of str to (str, float)
        Alias -> (C name, factor from the alias's unit to SI): ``x_deg`` -> (``x_rad``, pi/180),
        ``x_dps`` -> (``x_rad_s``, pi/180), for every key in rad or rad/s.
    """
    out = {}
    for name in keys:
        if name.endswith("_rad_s"):
            out[name[:-6] + "_dps"] = (name, DEG)
        elif name.endswith("_rad"):
            out[name[:-4] + "_deg"] = (name, DEG)
    return out


def unknown(key: str, where: str, known, what: str = "key") -> Bad:
    """The error for a key (or section) that a table does not have, with the closest known name.

    Parameters
    ----------
    key : str
        The name as the file spells it.
    where : str
        The dotted path of the table holding it ("" at the top level).
    known : iterable of str
        The names the table accepts.
    what : str, optional
        What a name is, in words ("key", "section", ...), for the message.

    Returns
    -------
    Bad
        The error to raise: "unknown key (did you mean ...?)" or the list of known names.
    """
    close = difflib.get_close_matches(key, list(known), n=1)
    hint = f" (did you mean {close[0]}?)" if close else f"; known {what}s: {', '.join(sorted(known))}"
    return Bad(f"{where}.{key}" if where else key, f"unknown {what}{hint}")


def section(data, where: str, keys: dict[str, Key], extra=(), origin: dict | None = None) -> dict:
    """The checked overrides of one table: C name -> value. Keys in ``extra`` pass unchecked.

    ``origin``, when given, receives C name -> the key as the file spells it (an alias or not).

    Parameters
    ----------
    data : object
        The table as parsed from TOML; must be a dict.
    where : str
        The table's dotted path in the file ("" at the top level), for error messages.
    keys : dict of str to Key
        The table's keys by C name; their ``_deg``/``_dps`` aliases are accepted too.
    extra : collection of str, optional
        Keys that pass unchecked (read by the caller itself).
    origin : dict or None, optional
        Filled with C name -> the key as the file spells it.

    Returns
    -------
    dict of str to object
        C name -> checked value (see :func:`value_of`), in SI units (aliases converted).

    Raises
    ------
    Bad
        On a non-table, an unknown key, a key given both as itself and as its alias, or a bad value.
    """
    if not isinstance(data, dict):
        raise Bad(where, f"must be a table, got {describe(data)}")
    alias = aliases(keys)
    out, seen = {}, {}
    for key, value in data.items():
        path = f"{where}.{key}" if where else key
        if key in extra:
            continue
        if key in keys:
            name, scale = key, 1.0
        elif key in alias:
            name, scale = alias[key]
        else:
            raise unknown(key, where, [*keys, *alias, *extra])
        if name in seen:
            raise Bad(path, f"give either {seen[name]} or {key}, not both")
        seen[name] = key
        out[name] = value_of(keys[name], value, path, scale)
    if origin is not None:
        origin.update(seen)
    return out
