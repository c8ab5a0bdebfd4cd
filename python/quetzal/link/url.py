"""Link URLs: ``udp:HOST:PORT`` (listen), ``udpout:HOST:PORT`` (send), ``serial:DEVICE:BAUD``.

``udp:`` behaves like QGroundControl: it binds HOST:PORT and replies to whoever sent the
last datagrams, which is how PX4 SITL and ``quetzal sitl`` (sending to 127.0.0.1:14550) are met.
``udpout:`` sends first, to a vehicle that listens. The URL is parsed here, apart from any
socket, so a bad one is a one-line :class:`LinkError` before anything opens.
"""

from __future__ import annotations

from dataclasses import dataclass

from quetzal.link.errors import LinkError

__all__ = ["LinkUrl", "parse_url", "STANDARD_BAUDS"]

# Rates a UART and an XBee both offer; others are refused as a likely typo.
STANDARD_BAUDS = (1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600)

_FORMS = "udp:HOST:PORT, udpout:HOST:PORT or serial:DEVICE:BAUD"


@dataclass(frozen=True)
class LinkUrl:
    """A parsed link URL. ``kind`` is 'udp' (listen), 'udpout' or 'serial'."""

    kind: str
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0

    def mavutil_device(self) -> str:
        """The device string pymavlink's mavutil.mavlink_connection takes.

        Returns
        -------
        str
            ``udpin:HOST:PORT``, ``udpout:HOST:PORT`` or the serial device path.
        """
        if self.kind == "udp":
            return f"udpin:{self.host}:{self.port}"
        if self.kind == "udpout":
            return f"udpout:{self.host}:{self.port}"
        return self.device

    def __str__(self) -> str:
        if self.kind == "serial":
            return f"serial:{self.device}:{self.baud}"
        return f"{self.kind}:{self.host}:{self.port}"


def _port(text: str, url: str) -> int:
    try:
        port = int(text)
    except ValueError:
        raise LinkError(f"{url!r}: the port {text!r} is not a number") from None
    if not 1 <= port <= 65535:
        raise LinkError(f"{url!r}: the port must be in [1, 65535], got {port}")
    return port


def parse_url(url: str) -> LinkUrl:
    """Parses a link URL.

    Parameters
    ----------
    url : str
        ``udp:HOST:PORT``, ``udpout:HOST:PORT`` or ``serial:DEVICE:BAUD`` (a standard baud rate).

    Returns
    -------
    LinkUrl
        The kind, host and port, or device and baud rate.

    Raises
    ------
    LinkError
        With a one-line message, when it is not one.
    """
    if not isinstance(url, str) or ":" not in url:
        raise LinkError(f"{url!r} is not a link URL (expected {_FORMS})")
    scheme, rest = url.split(":", 1)
    if scheme in ("udp", "udpout"):
        host, sep, port = rest.rpartition(":")
        if not sep or not host:
            raise LinkError(f"{url!r}: expected {scheme}:HOST:PORT, e.g. {scheme}:127.0.0.1:14550")
        return LinkUrl(scheme, host=host, port=_port(port, url))
    if scheme == "serial":
        device, sep, baud = rest.rpartition(":")
        if not sep or not device:
            raise LinkError(f"{url!r}: expected serial:DEVICE:BAUD, e.g. serial:/dev/ttyUSB0:57600")
        try:
            rate = int(baud)
        except ValueError:
            raise LinkError(f"{url!r}: the baud rate {baud!r} is not a number") from None
        if rate not in STANDARD_BAUDS:
            raise LinkError(f"{url!r}: {rate} is not a standard baud rate "
                            f"({', '.join(str(b) for b in STANDARD_BAUDS)})")
        return LinkUrl("serial", device=device, baud=rate)
    raise LinkError(f"{url!r}: unknown link type {scheme!r} (expected {_FORMS})")
