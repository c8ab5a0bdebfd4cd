"""Scenario files: TOML in, a frozen :class:`Scenario` out (the format is docs/scenarios.md).

:func:`load_scenario` reads a file; :func:`parse_scenario` checks an already
parsed dict. Both are pure: no compiled core is needed, and every problem is a
:class:`ScenarioError` whose message is one line naming the file, the key and
what is wrong. The parsed values are overrides of the C defaults, in SI, under
the C field names; :mod:`quetzal.sim.structs` turns them into C structs.
"""

from __future__ import annotations

import json
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

from quetzal.sim import keys as K
from quetzal.sim.schema import Bad, ScenarioError, describe, number, section, unknown, value_of

__all__ = ["Scenario", "Mount", "Sensors", "Firmware", "Command", "ScenarioError", "load_scenario",
           "parse_scenario", "DEFAULT_FIRMWARE_RATE_HZ"]

# The C core's default loop rate (qz_vehicle_default_settings; test_sim_scenario checks they
# agree): 1 kHz. The paper's scenarios give its 10 Hz acquisition rate explicitly.
DEFAULT_FIRMWARE_RATE_HZ = 1000.0
DEFAULT_PLANT_STEP_S = 1e-3
SECTIONS = ("scenario", "airframe", "sensors", "mount", "firmware", "script")
# A scenario's name is the default output folder (out/sim/NAME) and the plots' title: one plain
# file-name token, so that no name can reach outside that folder ("..", "a/b") or hide (".x").
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
_NOT_NAME = re.compile(r"[^A-Za-z0-9._-]+")


def name_from_stem(stem: str) -> str:
    """A file's stem as a scenario name: characters a name may not hold become ``_``.

    Parameters
    ----------
    stem : str
        A file name without its suffix.

    Returns
    -------
    str
        The stem with disallowed characters replaced by ``_``, leading ``._-`` removed, at most
        64 characters; "scenario" when nothing is left.
    """
    name = _NOT_NAME.sub("_", stem).lstrip("._-")[:64]
    return name or "scenario"


def _frozen(d: dict) -> Mapping[str, Any]:
    return MappingProxyType(dict(d))


def _empty():
    return field(default_factory=lambda: MappingProxyType({}))


@dataclass(frozen=True)
class Command:
    """One timed command of the [[script]]. ``motor`` is 1..4 as the paper numbers the rotors."""

    t_s: float
    cmd: str
    value: tuple = ()
    motor: int | None = None
    sensor: str | None = None
    axis: str | None = None
    fault: str | None = None
    mode: str | None = None
    duration_s: float | None = None  # None: until the end of the run (force, torque) or for good


@dataclass(frozen=True)
class Mount:
    """``kind`` is one of keys.MOUNT_KINDS; ``profile`` is ((t_s, rate rad/s), ...) for a rate table."""

    kind: str = "free"
    params: Mapping[str, Any] = _empty()
    profile: tuple = ()


@dataclass(frozen=True)
class Sensors:
    imu: Mapping[str, Any] = _empty()
    gyro: Mapping[str, Any] = _empty()
    acc: Mapping[str, Any] = _empty()


@dataclass(frozen=True)
class Firmware:
    """``gyro`` may hold ``m``/``b`` (the paper's per-axis fit) or ``cal_matrix``/``cal_bias``."""

    rate_hz: float = DEFAULT_FIRMWARE_RATE_HZ
    vehicle: Mapping[str, Any] = _empty()
    attitude: Mapping[str, Any] = _empty()
    esc: Mapping[str, Any] = _empty()
    gyro: Mapping[str, Any] = _empty()
    acc: Mapping[str, Any] = _empty()
    ahrs: Mapping[str, Any] = _empty()
    control: Mapping[str, Any] = _empty()
    supervisor: Mapping[str, Any] = _empty()


@dataclass(frozen=True)
class Scenario:
    """A checked scenario. ``text`` is the file's TOML (JSON when built from a dict)."""

    name: str
    description: str
    source: str
    duration_s: float
    seed: int
    log_rate_hz: float
    plant_step_s: float
    airframe: Mapping[str, Any]
    sensors: Sensors
    mount: Mount
    firmware: Firmware
    script: tuple
    text: str = ""


def read_scenario_file(path) -> tuple[str, dict]:
    """A scenario file's text and its TOML as a dict, unchecked; ScenarioError naming the file if it
    cannot be read or is not TOML.

    Parameters
    ----------
    path : str or os.PathLike
        The scenario TOML file (UTF-8).

    Returns
    -------
    tuple of (str, dict)
        The file's text and its parsed TOML.

    Raises
    ------
    ScenarioError
        When the file cannot be read or is not valid TOML.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(str(path), "file", f"cannot read it: {getattr(exc, 'strerror', None) or exc}") from None
    try:
        return text, tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(path), "TOML", str(exc)) from None


def load_scenario(path) -> Scenario:
    """Reads and checks a scenario file.

    Parameters
    ----------
    path : str or pathlib.Path
        A TOML scenario file (docs/scenarios.md); without a [scenario] name, the scenario is
        called after the file's stem.

    Returns
    -------
    Scenario
        The checked scenario, SI units throughout, with the file's text.

    Raises
    ------
    ScenarioError
        (a ValueError) On any problem: an unreadable file, bad TOML, an unknown key, a value
        out of range; one line naming the file and the key.
    """
    text, data = read_scenario_file(path)
    return parse_scenario(data, str(path), text=text, default_name=Path(path).stem)


def parse_scenario(data: dict, source: str = "scenario", text: str | None = None,
                   default_name: str | None = None) -> Scenario:
    """Checks a scenario already read into a dict (as tomllib returns it).

    Parameters
    ----------
    data : dict
        The scenario's sections as tomllib returns them (docs/scenarios.md).
    source : str
        What names the scenario in error messages (a file path, usually).
    text : str, optional
        The file's TOML, kept as :attr:`Scenario.text`; None: the JSON of ``data``.
    default_name : str, optional
        The name when the [scenario] table has none; None: the stem of ``source``.

    Returns
    -------
    Scenario
        The checked scenario.

    Raises
    ------
    ScenarioError
        (a ValueError) For an unknown section or key, or a bad value; one line naming the key.
    """
    try:
        return _parse(data, source, text, name_from_stem(default_name or Path(source).stem))
    except Bad as bad:
        raise ScenarioError(source, bad.key, bad.problem) from None


def _parse(data, source, text, default_name) -> Scenario:
    if not isinstance(data, dict):
        raise Bad("file", f"must be a table of sections, got {describe(data)}")
    for name in data:
        if name not in SECTIONS:
            raise unknown(name, "", SECTIONS, what="section")
    head = data.get("scenario")
    if not isinstance(head, dict):
        raise Bad("scenario", "missing [scenario] table (it needs at least duration_s)" if head is None
                  else f"must be a table, got {describe(head)}")
    texts = {k: head[k] for k in ("name", "description") if k in head}
    for k, v in texts.items():
        if not isinstance(v, str) or (k == "name" and not v.strip()):
            raise Bad(f"scenario.{k}", f"must be a {'non-empty ' if k == 'name' else ''}string, got {describe(v)}")
    if "name" in texts and not NAME.fullmatch(texts["name"].strip()):
        raise Bad("scenario.name", "must be one file-name token of up to 64 letters, digits, '.', '_' and '-', "
                  f"not starting with '.', '_' or '-' (it names the output folder), got {texts['name']!r}")
    top = section(head, "scenario", K.SCENARIO, extra=("name", "description"))
    if "duration_s" not in top:
        raise Bad("scenario.duration_s", "missing: how long the run lasts, s")

    firmware = _firmware(data.get("firmware", {}))
    log_rate = top.get("log_rate_hz", firmware.rate_hz)
    if log_rate > firmware.rate_hz:
        raise Bad("scenario.log_rate_hz",
                  f"must not exceed the firmware rate_hz {firmware.rate_hz:g}, got {log_rate:g}")
    sensors = data.get("sensors", {})
    imu = section(sensors, "sensors", K.IMU, extra=("gyro", "acc"))
    return Scenario(
        name=texts.get("name", default_name).strip(), description=texts.get("description", "").strip(),
        source=source, duration_s=top["duration_s"], seed=top.get("seed", 0), log_rate_hz=log_rate,
        plant_step_s=top.get("plant_step_s", DEFAULT_PLANT_STEP_S),
        airframe=_frozen(section(data.get("airframe", {}), "airframe", K.AIRFRAME)),
        sensors=Sensors(_frozen(imu), *(_frozen(section(sensors.get(s, {}), f"sensors.{s}", K.SENSOR))
                                        for s in K.SENSORS)),
        mount=_mount(data.get("mount", {})), firmware=firmware,
        script=_script(data.get("script", []), top["duration_s"]),
        text=text if text is not None else json.dumps(data, indent=1, default=str))


def _firmware(data) -> Firmware:
    top = section(data, "firmware", K.FIRMWARE,
                  extra=("attitude", "esc", "gyro", "acc", "ahrs", "control", "supervisor"))
    gyro = section(data.get("gyro", {}), "firmware.gyro", K.GYRO)
    if ("m" in gyro) != ("b" in gyro):
        raise Bad("firmware.gyro." + ("b" if "m" in gyro else "m"), "the paper's fit needs both m and b")
    if "m" in gyro and ("cal_matrix" in gyro or "cal_bias" in gyro):
        raise Bad("firmware.gyro.m", "give the calibration either as m and b or as cal_matrix and cal_bias")
    for i, m in enumerate(gyro.get("m", ())):
        if m == 0.0:
            raise Bad(f"firmware.gyro.m[{i}]", "must not be 0 (rate = (reading - b) / m)")
    return Firmware(rate_hz=top.pop("rate_hz", DEFAULT_FIRMWARE_RATE_HZ), vehicle=_frozen(top),
                    attitude=_frozen(section(data.get("attitude", {}), "firmware.attitude", K.ATTITUDE)),
                    esc=_frozen(section(data.get("esc", {}), "firmware.esc", K.ESC)), gyro=_frozen(gyro),
                    acc=_frozen(section(data.get("acc", {}), "firmware.acc", K.ACC)),
                    ahrs=_frozen(section(data.get("ahrs", {}), "firmware.ahrs", K.AHRS)),
                    control=_frozen(section(data.get("control", {}), "firmware.control", K.CONTROL)),
                    supervisor=_frozen(section(data.get("supervisor", {}), "firmware.supervisor", K.SUPERVISOR)))


def _mount(data) -> Mount:
    if not isinstance(data, dict):
        raise Bad("mount", f"must be a table, got {describe(data)}")
    kind = data.get("kind", "free")
    if kind not in K.MOUNT_KINDS:
        raise Bad("mount.kind", f"must be one of {', '.join(map(repr, K.MOUNT_KINDS))}, got {describe(kind)}")
    raw = dict(data)
    axis = raw.get("table_axis_body")
    if isinstance(axis, str):
        if axis not in K.TABLE_AXES:
            raise Bad("mount.table_axis_body", f"must be one of {', '.join(K.TABLE_AXES)} or 3 numbers, got {axis!r}")
        raw["table_axis_body"] = list(K.TABLE_AXES[axis])
    spelled: dict = {}
    params = section(raw, "mount", K.MOUNT, extra=("kind", "profile"), origin=spelled)
    for name in params:
        if name not in K.MOUNT_KEY_KINDS[kind]:
            owner = next(k for k, names in K.MOUNT_KEY_KINDS.items() if name in names)
            raise Bad(f"mount.{spelled[name]}", f"applies to kind = {owner!r}, not {kind!r}")
    if "table_axis_body" in params and not any(params["table_axis_body"]):
        raise Bad("mount.table_axis_body", "must not be the zero vector")
    profile = ()
    if "profile" in data:
        if kind != "rate_table":
            raise Bad("mount.profile", f"applies to kind = 'rate_table', not {kind!r}")
        profile = _profile(data["profile"])
    return Mount(kind, _frozen(params), profile)


def _profile(points) -> tuple:
    if not isinstance(points, list) or not points:
        raise Bad("mount.profile", f"must be a non-empty array of {{t_s, rate_dps}} tables, got {describe(points)}")
    if len(points) > 64:
        raise Bad("mount.profile", f"has {len(points)} points; the table takes at most 64 (QS_PROFILE_MAX)")
    out = []
    for i, point in enumerate(points):
        where = f"mount.profile[{i}]"
        p = section(point, where, K.PROFILE_POINT)
        for need in ("t_s", "rate_rad_s"):
            if need not in p:
                raise Bad(f"{where}.{'t_s' if need == 't_s' else 'rate_dps'}", "missing")
        if out and p["t_s"] <= out[-1][0]:
            raise Bad(f"{where}.t_s", f"times must ascend: {p['t_s']:g} after {out[-1][0]:g}")
        out.append((p["t_s"], p["rate_rad_s"]))
    return tuple(out)


def _script(entries, duration_s: float) -> tuple:
    if not isinstance(entries, list):
        raise Bad("script", f"must be an array of tables ([[script]]), got {describe(entries)}")
    out = []
    for i, entry in enumerate(entries):
        where = f"script[{i}]"
        if not isinstance(entry, dict):
            raise Bad(where, f"must be a table, got {describe(entry)}")
        cmd = entry.get("cmd")
        if cmd not in K.COMMANDS:
            raise Bad(f"{where}.cmd", ("missing" if cmd is None else f"unknown command {describe(cmd)}")
                      + f"; one of {', '.join(K.COMMANDS)}")
        required, optional = K.SCRIPT_KEYS[cmd]
        for key in entry:
            if key not in ("t_s", "cmd", *required, *optional):
                raise Bad(f"{where}.{key}", f"does not apply to cmd = {cmd!r} (it takes "
                          f"{', '.join(('t_s', *required, *optional))})")
        for key in ("t_s", *required):
            if key not in entry:
                raise Bad(f"{where}.{key}", f"missing (cmd = {cmd!r} needs {', '.join(('t_s', *required))})")
        got = {}
        for key, value in entry.items():
            path = f"{where}.{key}"
            if key == "value":
                got[key] = value_of(K.SCRIPT_VALUE[cmd], value, path)
            elif key in ("sensor", "axis", "fault", "mode"):
                value_of(K.SCRIPT_COMMON[key], value, path)  # checked; the name itself is kept
                got[key] = value
            elif key != "cmd":
                got[key] = number(K.SCRIPT_COMMON[key], value, path)
        if got["t_s"] > duration_s:
            raise Bad(f"{where}.t_s", f"{got['t_s']:g} s is after the end of the run (duration_s {duration_s:g})")
        value = got.pop("value", ())
        out.append(Command(cmd=cmd, value=value if isinstance(value, tuple) else (value,), **got))
    return tuple(sorted(out, key=lambda c: c.t_s))  # stable: equal times keep the file's order
