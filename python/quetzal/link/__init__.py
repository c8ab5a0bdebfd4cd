"""The ground side of the MAVLink link: one :func:`open_link` for UDP and serial, and helpers.

- :class:`Link` (connection.py): receive thread, 1 Hz GCS heartbeat, waiters, link quality,
  .tlog recording, signing.
- params.py: the parameter protocol (fetch all with retries, get, verified set, load a file).
- commands.py: COMMAND_LONG with COMMAND_ACK (arm, disarm, kill, motor test), MANUAL_CONTROL.
- capacity.py: telemetry bytes/s against a serial link's capacity.

Nothing here knows Quetzal's vehicle internals beyond the optional name<->path table used
to load a ``quetzal params`` document: any MAVLink vehicle (PX4, ArduPilot SITL) works.
"""

from __future__ import annotations

from quetzal.link.connection import GCS_COMPONENT_ID, GCS_SYSTEM_ID, Link, read_key_file
from quetzal.link.errors import CommandFailed, LinkError, LinkTimeout, ParamError
from quetzal.link.url import LinkUrl, parse_url

__all__ = ["open_link", "Link", "LinkUrl", "parse_url", "read_key_file", "LinkError", "LinkTimeout",
           "CommandFailed", "ParamError", "GCS_SYSTEM_ID", "GCS_COMPONENT_ID"]


def open_link(url: str, *, signing_key: bytes | None = None, tlog=None, heartbeat_hz: float = 1.0,
              source_system: int = GCS_SYSTEM_ID, source_component: int = GCS_COMPONENT_ID) -> Link:
    """Opens and starts a link.

    Parameters
    ----------
    url : str
        ``udp:HOST:PORT`` binds and replies to the sender, ``udpout:HOST:PORT`` sends there,
        ``serial:DEVICE:BAUD`` opens a serial port.
    signing_key : bytes, optional
        A 32-byte MAVLink 2 signing key (:func:`read_key_file`); None: unsigned.
    tlog : str or pathlib.Path, optional
        A .tlog to record the session to from the start.
    heartbeat_hz : float
        The ground station's HEARTBEAT rate, Hz (0: none).
    source_system, source_component : int
        The MAVLink ids the link sends as.

    Returns
    -------
    Link
        Started: its reader thread runs and it sends heartbeats; close it when done.

    Raises
    ------
    LinkError
        (one line) When the URL or the port is wrong.
    """
    from quetzal.link.mav import mavutil

    parsed = parse_url(url)
    mu = mavutil()
    ids = dict(source_system=source_system, source_component=source_component)
    try:
        if parsed.kind == "serial":
            conn = mu.mavserial(parsed.device, baud=parsed.baud, **ids)
        else:
            conn = mu.mavudp(f"{parsed.host}:{parsed.port}", input=parsed.kind == "udp", **ids)
    except (OSError, ValueError) as exc:
        verb = {"udp": "listen on", "udpout": "send to", "serial": "open"}[parsed.kind]
        where = parsed.device if parsed.kind == "serial" else f"{parsed.host}:{parsed.port}"
        reason = getattr(exc, "strerror", None) or (str(exc).splitlines() or [type(exc).__name__])[0]
        raise LinkError(f"cannot {verb} {where}: {reason}") from None
    link = Link(conn, parsed, heartbeat_hz=heartbeat_hz)
    if signing_key is not None:
        link.enable_signing(signing_key)
    if tlog is not None:
        link.start_tlog(tlog)
    return link.start()
