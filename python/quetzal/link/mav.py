"""pymavlink's mavutil, switched to MAVLink 2 (signing and the trimmed payloads need it)."""

from __future__ import annotations

import os

__all__ = ["mavutil", "mavlink", "enum_name"]


def mavutil():
    """The mavutil module, its global dialect on the MAVLink 2 wire protocol.

    Returns
    -------
    module
        ``pymavlink.mavutil``, with MAVLink 2 selected.
    """
    from pymavlink import mavutil as mu

    if mu.mavlink.WIRE_PROTOCOL_VERSION != "2.0":
        # mavutil picks v1 or v2 from this variable when a dialect is loaded; set it and reload.
        os.environ["MAVLINK20"] = "1"
        mu.set_dialect(mu.current_dialect)
    return mu


def mavlink():
    """The current dialect's generated module (constants, message classes).

    Returns
    -------
    module
        ``mavutil().mavlink``, the generated module of the current dialect.
    """
    return mavutil().mavlink


def enum_name(enum: str, value: int) -> str:
    """'MAV_RESULT', 4 -> 'MAV_RESULT_FAILED'; an unknown value -> 'MAV_RESULT 42'.

    Parameters
    ----------
    enum : str
        A MAVLink enum name, e.g. 'MAV_RESULT'.
    value : int
        One of its values.

    Returns
    -------
    str
        The entry's name, or "<enum> <value>" when the dialect has no such entry.
    """
    entry = mavlink().enums.get(enum, {}).get(value)
    return entry.name if entry is not None and not entry.name.endswith("_ENUM_END") else f"{enum} {value}"
