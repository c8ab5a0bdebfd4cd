"""The HIL lockstep frames (firmware/port/qemu-m4/flight/hil_uart1.c; firmware/port/qemu-m4/README.md).

Every frame is ``A5 5A type payload crc16``, little-endian, the CRC-16/CCITT-FALSE of type and
payload. Encoded and checked here with :mod:`struct` and :func:`binascii.crc_hqx`, not with the
board's code, so the test of the link compares two implementations of one written format.
"""

from __future__ import annotations

import binascii
import struct

SYNC = b"\xa5\x5a"
SENSOR, ACTUATOR, NAK = 0x01, 0x02, 0x03
# tick, time_us, gyro counts x3, acc counts x3, battery V, battery A, UART0 bytes sent so far
SENSOR_PAYLOAD = struct.Struct("<IQ3H3HffI")
# tick, ESC pulse widths us x4, armed, flight mode, frames the board dropped so far
ACTUATOR_PAYLOAD = struct.Struct("<I4fBBI")
# the tick the board expects next, frames it dropped so far
NAK_PAYLOAD = struct.Struct("<II")
PAYLOADS = {SENSOR: SENSOR_PAYLOAD, ACTUATOR: ACTUATOR_PAYLOAD, NAK: NAK_PAYLOAD}
HEAD, CRC = 3, 2


class FrameError(ValueError):
    """A frame that cannot be encoded (a field out of its type's range)."""


def _frame(kind: int, payload: bytes) -> bytes:
    body = bytes([kind]) + payload
    return SYNC + body + struct.pack("<H", binascii.crc_hqx(body, 0xFFFF))


def sensor_frame(tick: int, time_us: int, gyro, acc, battery_v: float, battery_a: float, gcs_bytes: int) -> bytes:
    try:
        payload = SENSOR_PAYLOAD.pack(tick, time_us, *gyro, *acc, battery_v, battery_a, gcs_bytes & 0xFFFFFFFF)
    except struct.error as e:
        raise FrameError(f"sensor frame for tick {tick}: {e}") from None
    return _frame(SENSOR, payload)


def actuator_frame(tick: int, pulse_us, armed: bool, mode: int, dropped: int) -> bytes:
    """What the board sends (for tests of the reader)."""
    return _frame(ACTUATOR, ACTUATOR_PAYLOAD.pack(tick, *pulse_us, int(armed), mode, dropped))


class FrameReader:
    """Splits a byte stream into checked frames; ``bad`` counts those dropped (CRC, type)."""

    def __init__(self):
        self._buf = bytearray()
        self.bad = 0

    def feed(self, data: bytes) -> list[tuple[int, tuple]]:
        self._buf += data
        out = []
        while True:
            start = self._buf.find(SYNC)
            if start < 0:
                del self._buf[:-1]  # the last byte may be the first of a sync word
                return out
            del self._buf[:start]
            if len(self._buf) < HEAD:
                return out
            fmt = PAYLOADS.get(self._buf[2])
            if fmt is None:
                self.bad += 1
                del self._buf[:2]
                continue
            end = HEAD + fmt.size + CRC
            if len(self._buf) < end:
                return out
            body = bytes(self._buf[2:end - CRC])
            (crc,) = struct.unpack_from("<H", self._buf, end - CRC)
            if crc != binascii.crc_hqx(body, 0xFFFF):
                self.bad += 1
                del self._buf[:2]  # resynchronise on the next sync word
                continue
            out.append((body[0], fmt.unpack(body[1:])))
            del self._buf[:end]
