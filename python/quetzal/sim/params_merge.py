"""A firmware parameter file (``quetzal params``) laid over a scenario's [firmware] before a run.

The parameter file's ``firmware.gyro`` and ``firmware.esc`` tables replace the keys of the same
names in the scenario's [firmware.gyro] and [firmware.esc]; other keys stay. A calibration given as
cal_matrix/cal_bias also removes the scenario's m/b, since the two forms exclude each other.
The merged scenario is stored as JSON (Scenario.text), so a log says which calibration it ran with.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

from quetzal.sim.scenario import ScenarioError

__all__ = ["merge_params", "read_params"]


def read_params(path) -> dict:
    """The parameter file's {'gyro': ..., 'esc': ...}; ScenarioError naming the file on any problem.

    Parameters
    ----------
    path : str or os.PathLike
        A parameter JSON file, as ``quetzal params`` writes it.

    Returns
    -------
    dict of str to dict
        Firmware section name ('gyro', 'esc', ...) -> its keys and values, in scenario units.

    Raises
    ------
    ScenarioError
        When the file cannot be read, is not JSON, or is not a parameter document.
    """
    from quetzal.calib.params import ParamsError, firmware_sections

    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(str(path), "file", f"cannot read it: {getattr(exc, 'strerror', None) or exc}") from None
    except json.JSONDecodeError as exc:
        raise ScenarioError(str(path), "JSON", f"not valid JSON: {exc.msg} at line {exc.lineno}") from None
    try:
        return firmware_sections(doc, str(path))
    except ParamsError as exc:
        raise ScenarioError(str(path), "params", str(exc).split(": ", 1)[-1]) from None


def merge_params(data: dict, sections: dict) -> dict:
    """A copy of the scenario dict ``data`` with ``sections`` ({'gyro': {...}, 'esc': {...}}) over [firmware].

    Parameters
    ----------
    data : dict
        A scenario as parsed from its TOML file; not modified.
    sections : dict of str to dict
        Section name -> keys, as :func:`read_params` returns them. A gyro calibration
        (``cal_matrix`` or ``cal_bias``) replaces the section's ``m`` and ``b``.

    Returns
    -------
    dict
        A deep copy of ``data`` with each section's keys laid over ``[firmware.<section>]``.
    """
    out = copy.deepcopy(data)
    firmware = out.setdefault("firmware", {})
    for name, values in sections.items():
        table = dict(firmware.get(name, {}))
        if name == "gyro" and ("cal_matrix" in values or "cal_bias" in values):
            table.pop("m", None)
            table.pop("b", None)
        table.update(copy.deepcopy(values))
        firmware[name] = table
    return out

