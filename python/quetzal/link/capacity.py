"""Will the telemetry fit the radio? Bytes per second of the stream rates against baud / 10.

A MAVLink 2 packet is 10 header bytes + payload + 2 CRC bytes (+ 13 when signed); the payload
is taken at its full length (MAVLink 2 trims trailing zero bytes, so real packets are at most
this long). An 8N1 serial byte costs 10 bits on the wire, so a link carries baud / 10 bytes/s.
"""

from __future__ import annotations

from dataclasses import dataclass

from quetzal.link.errors import LinkError
from quetzal.link.mav import mavlink

__all__ = ["TelemetryLoad", "wire_bytes", "telemetry_load", "capacity_warning", "capacity_note",
           "quetzal_stream_rates"]

HEADER_BYTES = 10
CRC_BYTES = 2
SIGNATURE_BYTES = 13


@dataclass(frozen=True)
class TelemetryLoad:
    bytes_per_s: float
    capacity_bytes_per_s: float
    per_message: dict             # name -> bytes/s

    @property
    def fraction(self) -> float:
        """The share of the link's capacity the telemetry takes.

        Returns
        -------
        float
            ``bytes_per_s / capacity_bytes_per_s``, dimensionless (above 1: the link cannot carry it).
        """
        return self.bytes_per_s / self.capacity_bytes_per_s


def wire_bytes(name: str, signed: bool = False) -> int:
    """Largest MAVLink 2 packet of message ``name`` (e.g. 'ATTITUDE': 10 + 28 + 2 = 40).

    Parameters
    ----------
    name : str
        A MAVLink message name of the current dialect, e.g. 'ATTITUDE'.
    signed : bool, optional
        Count the 13-byte signature of a signed link.

    Returns
    -------
    int
        Bytes on the wire: header, full (untruncated) payload and CRC, plus the signature if ``signed``.

    Raises
    ------
    LinkError
        When the dialect has no message of that name.
    """
    ml = mavlink()
    cls = next((c for c in ml.mavlink_map.values() if c.msgname == name), None)
    if cls is None:
        raise LinkError(f"{name!r} is not a MAVLink message of the {ml.__name__.split('.')[-1]} dialect")
    return HEADER_BYTES + cls.unpacker.size + CRC_BYTES + (SIGNATURE_BYTES if signed else 0)


def telemetry_load(rates_hz: dict, baud: int, signed: bool = False) -> TelemetryLoad:
    """Bytes/s of ``rates_hz`` ({message name: Hz}) on a ``baud`` 8N1 serial link.

    Parameters
    ----------
    rates_hz : dict of str to float
        Message name -> stream rate, Hz (>= 0; 0 is off).
    baud : int
        The serial link's baud rate, bit/s; 8N1 carries baud / 10 bytes/s.
    signed : bool, optional
        Count the signature on every packet.

    Returns
    -------
    TelemetryLoad
        Total bytes/s, the link's capacity in bytes/s and bytes/s per message.

    Raises
    ------
    LinkError
        For a non-positive baud rate, a negative rate or an unknown message.
    """
    if baud <= 0:
        raise LinkError(f"the baud rate must be positive, got {baud}")
    per = {}
    for name, hz in rates_hz.items():
        if hz < 0:
            raise LinkError(f"{name}: a rate cannot be negative ({hz:g} Hz)")
        if hz > 0:
            per[name] = hz * wire_bytes(name, signed)
    return TelemetryLoad(sum(per.values()), baud / 10.0, per)


def capacity_warning(load: TelemetryLoad, baud: int) -> str | None:
    """A one-line warning when the telemetry exceeds the link, else None.

    Parameters
    ----------
    load : TelemetryLoad
        The telemetry's load, from :func:`telemetry_load`.
    baud : int
        The link's baud rate, bit/s, named in the warning.

    Returns
    -------
    str or None
        The warning, naming the largest stream, when the load is above the capacity; None otherwise.
    """
    if load.fraction <= 1.0:
        return None
    worst = max(load.per_message, key=load.per_message.get)
    return (f"telemetry needs {load.bytes_per_s:.0f} B/s but a {baud}-baud link carries "
            f"{load.capacity_bytes_per_s:.0f} B/s ({100 * load.fraction:.0f} %); lower the stream rates "
            f"(the largest is {worst}, {load.per_message[worst]:.0f} B/s)")


def capacity_note(rates_hz: dict, baud: int, quiet: bool = False) -> str | None:
    """'warning: ...' when ``rates_hz`` exceed the link, else the load (None when ``quiet``);
    None too when a rate names a message this dialect does not know.

    Parameters
    ----------
    rates_hz : dict of str to float
        Message name -> stream rate, Hz.
    baud : int
        The serial link's baud rate, bit/s.
    quiet : bool, optional
        Say nothing (None) when the load fits.

    Returns
    -------
    str or None
        "warning: ..." when over capacity; "telemetry: X of Y B/s at N baud" when it fits and not ``quiet``;
        None otherwise.
    """
    try:
        load = telemetry_load(rates_hz, baud)
    except LinkError:
        return None
    warning = capacity_warning(load, baud)
    if warning:
        return "warning: " + warning
    return None if quiet else (f"telemetry: {load.bytes_per_s:.0f} of {load.capacity_bytes_per_s:.0f} B/s "
                               f"at {baud} baud")


def quetzal_stream_rates(values: dict, table) -> dict:
    """A Quetzal vehicle's configured rates {message: Hz} from its parameters {NAME: value}.

    The firmware's table (param_file.firmware_table) gives each SR_* parameter the path
    ``link.rate_hz[i]``, and the core's QZ_STREAM_<MESSAGE> constants name stream i's message.
    Empty when the parameters are not a Quetzal vehicle's.

    Parameters
    ----------
    values : dict of str to float
        The vehicle's parameters, NAME -> value (SR_* in Hz).
    table : iterable of TableEntry
        The firmware's parameter table, as :func:`quetzal.link.param_file.firmware_table` gives it.

    Returns
    -------
    dict of str to float
        Message name (e.g. 'ATTITUDE') -> configured rate, Hz.
    """
    from quetzal.core import lib

    streams = {getattr(lib, k): k.removeprefix("QZ_STREAM_") for k in dir(lib)
               if k.startswith("QZ_STREAM_") and k != "QZ_STREAM_COUNT"}
    rates = {}
    for entry in table:
        if entry.path.startswith("link.rate_hz[") and entry.name in values:
            index = int(entry.path[len("link.rate_hz["):-1])
            if index in streams:
                rates[streams[index]] = float(values[entry.name])
    return rates
