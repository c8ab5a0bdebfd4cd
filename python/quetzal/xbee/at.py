"""Configuring an XBee (802.15.4 or DigiMesh firmware) through AT command mode.

The sequence the Digi manuals give: stay silent for the guard time (GT, 1 s from the
factory), send ``+++`` without a carriage return, stay silent for GT again, and the radio
answers ``OK\\r``. Commands are ``AT`` + two letters + an optional hex value + ``\\r``; a set is
answered ``OK\\r`` (or ``ERROR\\r``), a query by the value in hex. ATWR keeps the settings over a
power cycle, ATCN leaves command mode and applies them (a new ATBD takes effect there).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

__all__ = ["XBeeError", "XBeeSettings", "BAUD_CODES", "configure", "open_port"]

# ATBD: the interface rate as an index, common to the 802.15.4 and DigiMesh firmware.
BAUD_CODES = {1200: 0, 2400: 1, 4800: 2, 9600: 3, 19200: 4, 38400: 5, 57600: 6, 115200: 7, 230400: 8}


class XBeeError(RuntimeError):
    """The radio did not answer or refused a setting; the message is one line."""


@dataclass(frozen=True)
class XBeeSettings:
    pan: int                      # ATID, network (PAN) id, 0..0xFFFF
    addr: int                     # ATMY, this radio's 16-bit address, 0..0xFFFF
    dest: int                     # ATDL with ATDH = 0: the peer's 16-bit address, 0..0xFFFF (0xFFFF broadcast)
    baud: int                     # ATBD, as a rate in baud

    def __post_init__(self):
        for name, value, top in (("pan", self.pan, 0xFFFF), ("addr", self.addr, 0xFFFF), ("dest", self.dest, 0xFFFF)):
            if not 0 <= value <= top:
                raise XBeeError(f"--{name} must be in [0, {top:X}] (hex), got {value:X}")
        if self.baud not in BAUD_CODES:
            raise XBeeError(f"an XBee runs at {', '.join(map(str, BAUD_CODES))} baud, not {self.baud}")

    def commands(self) -> list[tuple[str, int]]:
        # DH = 0 with DL < 0xFFFF selects 16-bit addressing to the peer's MY.
        return [("ID", self.pan), ("MY", self.addr), ("DH", 0), ("DL", self.dest), ("BD", BAUD_CODES[self.baud])]


def open_port(path: str, baud: int):
    """The radio's serial port, 8N1, no flow control."""
    import serial

    try:
        return serial.Serial(path, baud, timeout=0.05, rtscts=False, dsrdtr=False, xonxoff=False)
    except (serial.SerialException, OSError, ValueError) as exc:
        raise XBeeError(f"cannot open {path}: {getattr(exc, 'strerror', None) or exc}") from None


def _read_line(port, timeout: float) -> str | None:
    """One \\r-terminated answer, or None when none comes within ``timeout`` s."""
    buf = bytearray()
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        chunk = port.read(1)
        if chunk == b"\r":
            return buf.decode("ascii", "replace").strip()
        buf.extend(chunk)
    return None


def _command(port, text: str, timeout: float) -> str:
    port.write(f"AT{text}\r".encode("ascii"))
    answer = _read_line(port, timeout)
    if answer is None:
        raise XBeeError(f"no answer to AT{text} within {timeout:g} s")
    if answer == "ERROR":
        raise XBeeError(f"the radio refused AT{text}")
    return answer


def enter_command_mode(port, guard_s: float, timeout: float) -> None:
    port.reset_input_buffer()
    time.sleep(guard_s)           # silence before: the guard time is the protocol here
    port.write(b"+++")
    port.flush()
    answer = _read_line(port, guard_s + timeout)
    if answer != "OK":
        seen = f" (it sent {answer!r})" if answer else ""
        raise XBeeError(f"no OK after +++ on {port.port} at {port.baudrate} baud{seen}: is an XBee in transparent "
                        f"mode connected at that rate (--port-baud), with a guard time below {guard_s:g} s?")


def configure(port, settings: XBeeSettings, *, guard_s: float = 1.1, timeout: float = 1.0) -> dict[str, int]:
    """Sets ID, MY, DH, DL and BD, reads them back, ATWR, ATCN; returns the values read back."""
    enter_command_mode(port, guard_s, timeout)
    for cmd, value in settings.commands():
        answer = _command(port, f"{cmd}{value:X}", timeout)
        if answer != "OK":
            raise XBeeError(f"AT{cmd}{value:X}: expected OK, the radio sent {answer!r}")
    read = {}
    for cmd, value in settings.commands():
        answer = _command(port, cmd, timeout)
        try:
            read[cmd] = int(answer, 16)
        except ValueError:
            raise XBeeError(f"AT{cmd}: the radio answered {answer!r}, not a hex value") from None
        if read[cmd] != value:
            raise XBeeError(f"AT{cmd} reads back {read[cmd]:X}, not the {value:X} just set")
    for cmd in ("WR", "CN"):
        answer = _command(port, cmd, timeout)
        if answer != "OK":
            raise XBeeError(f"AT{cmd}: expected OK, the radio sent {answer!r}")
    return read
