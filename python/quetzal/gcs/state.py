"""What the ground station knows of the vehicle: the latest of each message, and its status texts.

Filled by the link's receive thread (:meth:`VehicleState.on_message` is a Link listener), read
by the UI on its own timer; each update is one dict store or deque append, which need no lock.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass

from quetzal.link.mav import enum_name, mavlink

__all__ = ["VehicleState", "Attitude", "Battery"]

UINT16_MAX = 65535


@dataclass(frozen=True)
class Attitude:
    roll: float                   # rad
    pitch: float
    yaw: float


@dataclass(frozen=True)
class Battery:
    voltage_v: float | None
    current_a: float | None
    remaining_pct: int | None


class VehicleState:
    def __init__(self, max_texts: int = 200):
        self.latest: dict[str, object] = {}
        self.texts: deque[tuple[float, str]] = deque(maxlen=max_texts)
        self._pending_texts: deque[str] = deque()

    def on_message(self, msg) -> None:
        name = msg.get_type()
        self.latest[name] = msg
        if name == "STATUSTEXT":
            severity = enum_name("MAV_SEVERITY", msg.severity).removeprefix("MAV_SEVERITY_")
            line = f"vehicle {severity.lower()}: {msg.text}"
            self.texts.append((time.time(), line))
            self._pending_texts.append(line)

    def new_texts(self) -> list[str]:
        """Status texts that arrived since the last call."""
        out = []
        while self._pending_texts:
            out.append(self._pending_texts.popleft())
        return out

    @property
    def armed(self) -> bool | None:
        hb = self.latest.get("HEARTBEAT")
        if hb is None:
            return None
        return bool(hb.base_mode & mavlink().MAV_MODE_FLAG_SAFETY_ARMED)

    def attitude(self) -> Attitude | None:
        m = self.latest.get("ATTITUDE")
        return None if m is None else Attitude(m.roll, m.pitch, m.yaw)

    def motor_pulses_us(self, n: int = 4) -> list[int] | None:
        m = self.latest.get("SERVO_OUTPUT_RAW")
        return None if m is None else [getattr(m, f"servo{i + 1}_raw") for i in range(n)]

    def battery(self) -> Battery | None:
        m = self.latest.get("BATTERY_STATUS")
        if m is not None:
            cells = [v for v in m.voltages if v != UINT16_MAX]
            volts = sum(cells) / 1000.0 if cells else None
            return Battery(volts, m.current_battery / 100.0 if m.current_battery >= 0 else None,
                           m.battery_remaining if m.battery_remaining >= 0 else None)
        m = self.latest.get("SYS_STATUS")
        if m is not None:
            return Battery(m.voltage_battery / 1000.0 if m.voltage_battery != UINT16_MAX else None,
                           m.current_battery / 100.0 if m.current_battery >= 0 else None,
                           m.battery_remaining if m.battery_remaining >= 0 else None)
        return None

    def finite_attitude_deg(self) -> tuple[float, float, float] | None:
        a = self.attitude()
        if a is None or not all(math.isfinite(v) for v in (a.roll, a.pitch, a.yaw)):
            return None
        return math.degrees(a.roll), math.degrees(a.pitch), math.degrees(a.yaw)
