"""Every option of every `quetzal` subcommand parses a valid value (issue 15).

`quetzal sitl --duration 5` once exited 2 ("invalid _finite value: '5'") because its argparse type was
the bounded-float factory itself, not a type made by it; no test gave the option a value. Here the
parser is walked (every subcommand and sub-subcommand, as test_cli_bad_inputs.py does) and every
argument, positionals included, is given valid values on a command line that argparse must accept.
Only parsing happens (``build_parser().parse_args``): no command runs.

The valid values come from the argument itself:

- an option without a value (``store_true`` ...): the option alone;
- ``choices``: every choice;
- a bounded type made by :mod:`quetzal.clitypes` (``finite``, ``count``): the default and both
  ends of its range, read from the type's closure;
- ``int`` or ``float``: the default;
- a string or ``Path``: the default if it is a string, else a placeholder (argparse cannot refuse
  a string; what the command makes of it is test_cli_bad_inputs.py's business);
- any other type: a string default (argparse itself would parse it with the type), else a row of
  ``VALID`` below.

An argument none of these covers fails ``test_every_argument_has_a_valid_value`` with its name, so
``VALID`` stays complete as options are added. A row of ``VALID`` wins over the derived values.
"""

from __future__ import annotations

import argparse
import inspect
import math
from pathlib import Path
from typing import NamedTuple

import pytest

from quetzal import clitypes
from quetzal.cli import build_parser
from quetzal.errors import UsageError

# Explicit valid values, by "command path" + " " + the option's first option string (or a
# positional's dest): for types whose valid inputs cannot be derived, and for a few strings where a
# realistic value reads better than a placeholder.
VALID: dict[str, list[str]] = {
    "xbee setup --pan": ["0", "3332", "FFFF"],   # hex, 0 to FFFF
    "xbee setup --addr": ["1", "ffff"],
    "xbee setup --dest": ["2", "FFFF"],
    "gcs url": ["udp:127.0.0.1:14550", "serial:/dev/ttyUSB0:57600"],
    "gcs param get name": ["FS_LINK_TIMEOUT"],
    "gcs param set name": ["FS_LINK_TIMEOUT"],
    "sim --set": ["scenario.duration_s=1"],
    "hil --set": ["scenario.duration_s=1"],
    "noise --columns": ["gx,gy,gz,ax,ay,az"],
    "sitl --bind": ["127.0.0.1:0", "0.0.0.0:14551"],
    "sitl --gcs": ["udp:127.0.0.1:14550", "udp:192.168.1.20:14560"],
}

_NO_VALUE = (argparse._StoreTrueAction, argparse._StoreFalseAction, argparse._StoreConstAction,
             argparse._AppendConstAction, argparse._CountAction, argparse.BooleanOptionalAction)
_SKIP = (argparse._HelpAction, argparse._VersionAction, argparse._SubParsersAction)  # they exit, or route


# -------------------------------------------------------------------------------------------
# The parser's tree


def _subparsers(parser):
    return next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)


def _routes() -> dict[tuple, list]:
    """For the top parser and every subcommand below it, by path ("gcs", "param", "set"): the chain
    of (path, parser) from the top down to it, all from one build_parser()."""
    chains = {}

    def walk(chain):
        path, parser = chain[-1]
        chains[path] = chain
        sub = _subparsers(parser)
        for name, child in (sub.choices.items() if sub else ()):
            walk([*chain, ((*path, name), child)])

    walk([((), build_parser())])
    return chains


def _key(path, action) -> str:
    name = action.option_strings[0] if action.option_strings else action.dest
    return " ".join((*path, name))


def _bounded(kind):
    """The (low, high) of a type made by quetzal.clitypes.finite/count, else None."""
    if getattr(kind, "__module__", None) != clitypes.__name__:
        return None
    if getattr(kind, "__qualname__", "") not in ("finite.<locals>.parse", "count.<locals>.parse"):
        return None
    bounds = inspect.getclosurevars(kind).nonlocals
    return bounds["low"], bounds["high"]


def _text(value) -> str:
    """A number as a user would type it. argparse takes a word starting with "-" for an option unless
    it looks like a negative number to it, and (Python 3.11) "-3.4e+38" does not: such a bound is
    written out in full ("-339999...488"), which it does take."""
    text = repr(value) if isinstance(value, float) else str(value)
    if text.startswith("-") and not argparse.ArgumentParser()._negative_number_matcher.match(text):
        text = str(int(value)) if float(value).is_integer() else format(value, "f")
    return text


def _placeholder(action) -> str:
    """A string for a str/Path argument without a default: its metavar as a file-ish name."""
    name = action.metavar if isinstance(action.metavar, str) else action.dest
    return name.lower().replace("_", "-")


def valid_values(path, action) -> tuple[list[str], str]:
    """The valid texts for one value of ``action``, and how they were found (or ``[]`` and why not)."""
    key = _key(path, action)
    if key in VALID:
        return list(VALID[key]), "table"
    kind = action.type
    if kind in (clitypes.finite, clitypes.count):
        return [], (f"its type is the factory quetzal.clitypes.{kind.__name__} itself, which argparse calls "
                    f"with the text: call it, type={kind.__name__}(kind, low, high)")
    if action.choices is not None:
        return [_text(c) for c in action.choices], "choices"
    bounds = _bounded(kind)
    if bounds is not None:
        # The default first: it is the value a required argument's neighbours are given.
        texts = [_text(v) for v in ([action.default] if action.default is not None else []) + list(bounds)]
        return list(dict.fromkeys(texts)), "range"
    if kind in (int, float):
        if action.default is not None:
            return [_text(action.default)], "default"
        return [], f"type {kind.__name__} with no default: add a row to VALID"
    if kind in (None, str, Path):
        if isinstance(action.default, (str, Path)) and str(action.default):
            return [str(action.default)], "default"
        return [_placeholder(action)], "string"
    if isinstance(action.default, str):
        return [action.default], "default"
    name = getattr(kind, "__qualname__", repr(kind))
    return [], f"type {name} gives no valid value to derive: add a row to VALID"


def _count_of(action) -> int:
    """How many values one occurrence takes, for the argv built here."""
    if isinstance(action.nargs, int):
        return action.nargs
    return 2 if action.nargs in ("+", "*") else 1


def _section(path, parser, given: dict) -> tuple[list[str], list[str]]:
    """The words of one level: its required (or given) positionals and options; ``given`` maps an
    action to the words that give it. Also returns what could not be given a value."""
    words, missing = [], []
    positionals, options = [], []
    for action in parser._actions:
        if isinstance(action, _SKIP):
            continue
        if action in given:
            (options if action.option_strings else positionals).append(given[action])
        elif action.required:
            texts, why = valid_values(path, action)
            if not texts:
                missing.append(f"{_key(path, action)}: {why}")
                continue
            one = [texts[0]] * _count_of(action)
            (options if action.option_strings else positionals).append(
                [action.option_strings[0], *one] if action.option_strings else one)
    for w in positionals:
        words += w
    for w in options:
        words += w
    return words, missing


def _argv(chain, given: dict) -> tuple[list[str], list[str]]:
    """The command line down ``chain`` (a list of (path, parser)), continuing through required
    subcommands (their first) to one that runs, with ``given`` (action -> words) at its level; and
    the required arguments on the way that have no valid value."""
    chain = list(chain)
    while (sub := _subparsers(chain[-1][1])) is not None and sub.required:
        name, child = next(iter(sub.choices.items()))
        chain.append(((*chain[-1][0], name), child))
    argv, missing = [], []
    for path, parser in chain:
        if path:
            argv.append(path[-1])
        words, lacking = _section(path, parser, given)
        argv += words
        missing += lacking
    return argv, missing


# -------------------------------------------------------------------------------------------
# The cases


class Case(NamedTuple):
    name: str          # the test id: path, option, value
    key: str           # the argument, as in VALID
    argv: list[str]
    action: argparse.Action
    texts: list[str]   # the value(s) given, [] for a flag
    why: str           # where the value came from
    lacking: list[str]  # required arguments on the way without a valid value


def _cases() -> tuple[list[Case], list[str]]:
    """A case for every valid value of every argument of every subcommand; and the arguments with
    no valid value to give."""
    cases, missing = [], []
    for path, chain in _routes().items():
        for action in chain[-1][1]._actions:
            if isinstance(action, _SKIP):
                continue
            key = _key(path, action)
            if isinstance(action, _NO_VALUE):
                for opt in action.option_strings:
                    argv, lacking = _argv(chain, {action: [opt]})
                    cases.append(Case(" ".join((*path, opt)), key, argv, action, [], "flag", lacking))
                continue
            if action.nargs == 0:
                missing.append(f"{key}: a {type(action).__name__} that takes no value, not known here")
                continue
            texts, why = valid_values(path, action)
            if not texts:
                missing.append(f"{key}: {why}")
                continue
            if action.option_strings:
                runs = [(action.option_strings[0], t) for t in texts]
                runs += [(opt, texts[0]) for opt in action.option_strings[1:]]
            else:
                runs = [(None, t) for t in texts]
            n = _count_of(action)
            for opt, text in runs:
                argv, lacking = _argv(chain, {action: ([opt] if opt else []) + [text] * n})
                cases.append(Case(" ".join((*path, opt or action.dest, text)), key, argv, action, [text] * n,
                                  why, lacking))
    return cases, missing


CASES, MISSING = _cases()


def test_every_argument_has_a_valid_value():
    assert not MISSING, ("arguments with no way to derive a valid value; give each a type from "
                         "quetzal.clitypes, choices, a default, or a row in VALID (test_cli_options.py):\n  "
                         + "\n  ".join(MISSING))


def test_table_rows_name_real_arguments():
    known = {_key(path, a) for path, chain in _routes().items() for a in chain[-1][1]._actions}
    stale = sorted(set(VALID) - known)
    assert not stale, f"rows of VALID for arguments the parser does not have: {stale}"


def test_every_argument_of_every_subcommand_has_cases():
    routes = _routes()
    for expected in [("sitl",), ("calibrate", "gyro"), ("gcs",), ("gcs", "param", "set"), ("xbee", "setup"),
                     ("bench", "link"), ("log", "plot")]:
        assert expected in routes, expected
    covered = {c.key for c in CASES}
    for path, chain in routes.items():
        for action in chain[-1][1]._actions:
            key = _key(path, action)
            assert isinstance(action, _SKIP) or key in covered or any(m.startswith(key + ":") for m in MISSING), key
    for opt in ("--duration", "--speed", "--latency", "--loss"):  # issue 15's four
        assert f"sitl {opt}" in covered, opt


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_option_accepts_a_valid_value(case: Case):
    name, _, argv, action, texts, why, lacking = case
    dest = action.dest
    assert not lacking, f"{name}: the command line needs arguments without a valid value: {lacking}"
    try:
        args = build_parser().parse_args(argv)
    except UsageError as e:
        pytest.fail(f"quetzal {' '.join(argv)}: refused a valid value ({why}): {e}")
    except SystemExit as e:
        pytest.fail(f"quetzal {' '.join(argv)}: argparse exited ({e.code}) on a valid value ({why})")
    assert hasattr(args, dest), f"{name}: parsed, but no {dest!r} in the namespace"
    if not texts:
        return
    value = getattr(args, dest)
    if isinstance(action, argparse._AppendAction):
        value = value[-1]
    values = value if isinstance(value, list) else [value]
    assert len(values) == len(texts), f"{name}: {len(texts)} value(s) given, parsed {value!r}"
    for text, got in zip(texts, values):
        # A type that hands back a function (a factory used as the type) is no value either.
        assert not callable(got), f"{name}: {text!r} parsed to {got!r}, a callable"
        bounds = _bounded(action.type)
        if bounds is not None:
            want = (float if "finite" in action.type.__qualname__ else int)(text)
            assert got == want and type(got) is type(want), f"{name}: {text!r} parsed to {got!r}"
            assert bounds[0] <= got <= bounds[1] and math.isfinite(got)
        elif action.choices is not None:
            assert got in action.choices, f"{name}: {text!r} parsed to {got!r}, not one of the choices"
        elif action.type in (None, str):
            assert got == text
        elif action.type is Path:
            assert got == Path(text)
