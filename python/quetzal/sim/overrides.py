"""``quetzal sim --set KEY=VALUE``: one scenario file, varied from the command line.

A run about another axis, or a shorter one, is the same documented experiment with one or two
values changed; copying the file for it would leave several near-copies to keep in step.

``KEY`` is a dotted path into the scenario's TOML tables, the way error messages name keys
(``mount.table_axis_body``, ``firmware.esc.rate_hz``, ``script[3].t_s``): a missing table on the
way is created, an index must name an existing array entry. ``VALUE`` is parsed as a TOML value
(``10.0``, ``[0.64, 0.63, 0.627]``, ``"y"``, ``[{t_s = 0.0, rate_dps = 0.0}]``); a bare word that is
not TOML (``y``, ``-x``, ``stabilized``) is taken as a string, so shells need no nested quotes. The
assignment replaces what was there. The result goes through the same scenario parser as a file, so
an unknown key or a bad value is a one-line ScenarioError naming the key.
"""

from __future__ import annotations

import copy
import re
import tomllib
from pathlib import Path

from quetzal.sim.scenario import Scenario, ScenarioError, load_scenario, parse_scenario, read_scenario_file
from quetzal.sim.schema import describe

__all__ = ["parse_assignment", "apply_assignments", "load_scenario_for_run"]

_PART = re.compile(r"([A-Za-z0-9_-]+)((?:\[\d+\])*)$")
_BARE_WORD = re.compile(r"[A-Za-z_+-][A-Za-z0-9_.+-]*$")
SOURCE = "--set"


def parse_assignment(text: str) -> tuple[tuple, object]:
    """``"a.b[2].c=VALUE"`` -> (("a", "b", 2, "c"), value); ScenarioError for a malformed one.

    Parameters
    ----------
    text : str
        One ``--set`` argument, ``KEY=VALUE``: a dotted key whose parts may be indexed (``name[0]``),
        and a TOML value.

    Returns
    -------
    tuple
        (path, value): the key as a tuple of names (str) and indices (int), and the parsed value.

    Raises
    ------
    ScenarioError
        When there is no ``=``, a part is not a key name, or the value does not parse.
    """
    key, eq, value = text.partition("=")
    key = key.strip()
    if not eq or not key:
        raise ScenarioError(SOURCE, text or "''", "must be KEY=VALUE, e.g. mount.table_axis_body=y")
    path: list = []
    for part in key.split("."):
        match = _PART.match(part)
        if not match:
            raise ScenarioError(SOURCE, key, f"{part!r} is not a key name (letters, digits, _ and -, "
                                             "optionally indexed as name[0])")
        path.append(match.group(1))
        path += [int(i) for i in re.findall(r"\d+", match.group(2))]
    return tuple(path), _value(key, value.strip())


def _value(key: str, text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError as exc:
        if _BARE_WORD.match(text):
            return text
        raise ScenarioError(SOURCE, key, f"{text!r} is neither a TOML value nor one bare word ({exc})") from None


def apply_assignments(data: dict, assignments) -> dict:
    """A copy of the scenario dict ``data`` with each (path, value) of ``assignments`` set, in order.

    Parameters
    ----------
    data : dict
        A scenario as parsed from its TOML file; not modified.
    assignments : iterable of (tuple, object)
        (path, value) pairs, as :func:`parse_assignment` returns them.

    Returns
    -------
    dict
        A deep copy of ``data`` with every value set, missing tables created.

    Raises
    ------
    ScenarioError
        When a path runs through something that is not a table, or an index is out of range.
    """
    out = copy.deepcopy(data)
    for path, value in assignments:
        node, where = out, ""
        for step, nxt in zip(path, path[1:]):
            node = _child(node, step, nxt, where)
            where = _join(where, step)
        last = path[-1]
        if isinstance(last, int):
            _check_index(node, last, where)
        elif not isinstance(node, dict):
            raise ScenarioError(SOURCE, _join(where, last), f"{where} is {describe(node)}, not a table")
        node[last] = copy.deepcopy(value)
    return out


def _child(node, step, nxt, where: str):
    """The table or array under ``node[step]``; a missing table is created when ``nxt`` is a key."""
    here = _join(where, step)
    if isinstance(step, int):
        _check_index(node, step, where)
    elif not isinstance(node, dict):
        raise ScenarioError(SOURCE, here, f"{where} is {describe(node)}, not a table")
    elif step not in node and not isinstance(nxt, int):
        node[step] = {}
    elif step not in node:
        raise ScenarioError(SOURCE, here, "no such array to index")
    child = node[step]
    if not isinstance(child, (dict, list)):
        raise ScenarioError(SOURCE, here, f"is {describe(child)}, not a table or an array")
    return child


def _check_index(node, index: int, where: str) -> None:
    if not isinstance(node, list):
        raise ScenarioError(SOURCE, f"{where}[{index}]", f"{where} is {describe(node)}, not an array")
    if index >= len(node):
        raise ScenarioError(SOURCE, f"{where}[{index}]", f"index out of range ({where} has {len(node)} entries)")


def _join(where: str, step) -> str:
    if isinstance(step, int):
        return f"{where}[{step}]"
    return f"{where}.{step}" if where else step


def load_scenario_for_run(path, params=None, assignments: tuple = ()) -> Scenario:
    """The scenario file at ``path``, with a ``quetzal params`` file laid over its [firmware]
    (``params``) and then the ``--set`` assignments (texts), so the command line has the last word.

    Without either it is :func:`load_scenario` (the log keeps the file's TOML); otherwise the merged
    scenario is checked as a dict and stored as JSON, so a log says what it ran with.

    Parameters
    ----------
    path : str or os.PathLike
        The scenario TOML file.
    params : str or os.PathLike or None, optional
        A parameter JSON file (``quetzal params``) whose sections replace those of [firmware].
    assignments : tuple of str, optional
        ``KEY=VALUE`` texts (``--set``), applied last, in order.

    Returns
    -------
    Scenario
        The checked scenario; its source names the file, the parameter file and ``--set`` when used.

    Raises
    ------
    ScenarioError
        On any problem with the file, the parameter file or an assignment.
    """
    if not params and not assignments:
        return load_scenario(path)
    parsed = [parse_assignment(a) for a in assignments]  # a typo fails before the file is read
    path = Path(path)
    _, data = read_scenario_file(path)
    source = str(path)
    if params:
        from quetzal.sim.params_merge import merge_params, read_params

        data, source = merge_params(data, read_params(params)), f"{source} + {params}"
    if parsed:
        data, source = apply_assignments(data, parsed), f"{source} + --set"
    return parse_scenario(data, source, default_name=path.stem)
