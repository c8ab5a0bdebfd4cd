"""Text pictures for the terminal UI: an artificial horizon, bars, the link line. Pure functions.

The horizon is the pilot's view: when the vehicle rolls right (positive roll, right side down)
the horizon tilts the other way, rising on the right; when the nose goes up (positive pitch) the
horizon sinks. ``pitch_full`` is the pitch that moves it from the centre to the frame's edge.
"""

from __future__ import annotations

import math

__all__ = ["horizon", "bar", "pulse_bars", "link_line", "battery_line", "attitude_lines"]

SKY, GROUND, CENTRE = " ", "▒", "+"


def horizon(roll: float, pitch: float, width: int = 21, height: int = 9,
            pitch_full: float = math.radians(30.0)) -> list[str]:
    """``height`` rows of ``width`` characters; ground cells are ▒. Angles in rad."""
    rows = []
    # Terminal cells are about twice as tall as wide: one row spans two columns' worth of height.
    half_w, half_h = (width - 1) / 2.0, (height - 1) / 2.0
    slope = math.tan(max(min(roll, 1.5), -1.5)) * 0.5
    level = -pitch / pitch_full * half_h
    for r in range(height):
        v = half_h - r                                   # row height above the centre, in rows
        line = []
        for c in range(width):
            u = c - half_w                               # column offset, in columns
            ground = v < level + slope * u
            line.append(CENTRE if (r == round(half_h) and c == round(half_w)) else GROUND if ground else SKY)
        rows.append("".join(line))
    return rows


def bar(fraction: float, width: int = 20) -> str:
    """A bar of ``width`` cells, ``fraction`` in [0, 1] filled (clamped)."""
    if not math.isfinite(fraction):
        fraction = 0.0
    filled = int(round(min(max(fraction, 0.0), 1.0) * width))
    return "█" * filled + "·" * (width - filled)


def pulse_bars(pulses_us: list[int] | None, low_us: int = 1000, high_us: int = 2000,
               period_us: int = 20000) -> list[str]:
    """One line per motor: its ESC pulse, duty and a bar over the nominal 1.0-2.0 ms range."""
    if pulses_us is None:
        return ["motors: no SERVO_OUTPUT_RAW yet"]
    return [f"M{i + 1} {p:4d} us {100.0 * p / period_us:5.2f} % {bar((p - low_us) / (high_us - low_us), 16)}"
            for i, p in enumerate(pulses_us)]


def attitude_lines(deg: tuple[float, float, float] | None) -> list[str]:
    if deg is None:
        return ["attitude: no ATTITUDE yet"]
    roll, pitch, yaw = deg
    return [f"roll  {roll:+7.1f} deg", f"pitch {pitch:+7.1f} deg", f"yaw   {yaw:+7.1f} deg"]


def link_line(url: str, vehicle, armed, quality, lost_after_s: float, recording: str | None) -> str:
    """'udp:... | vehicle 1/1 ARMED | loss 0.0 % | 59 msg/s 1.9 kB/s | hb 0.1 s | REC x.tlog'."""
    if vehicle is None:
        state = "waiting for a vehicle heartbeat"
    else:
        age = quality.heartbeat_age_s
        lost = age is None or age > lost_after_s
        state = (f"vehicle {vehicle[0]}/{vehicle[1]} "
                 + ("LINK LOST" if lost else "ARMED" if armed else "disarmed")
                 + (f" (no heartbeat for {age:.1f} s)" if lost and age is not None else ""))
    parts = [url, state, f"loss {quality.loss_pct:.1f} %",
             f"{quality.rx_hz:.0f} msg/s {quality.rx_bytes_per_s / 1000.0:.1f} kB/s"]
    if quality.heartbeat_age_s is not None:
        parts.append(f"hb {quality.heartbeat_age_s:.1f} s ago")
    parts.append(f"REC {recording}" if recording else "not recording")
    return " | ".join(parts)


def battery_line(battery) -> str:
    if battery is None:
        return "battery: no BATTERY_STATUS or SYS_STATUS yet"
    v = "?" if battery.voltage_v is None else f"{battery.voltage_v:.2f} V"
    a = "?" if battery.current_a is None else f"{battery.current_a:.1f} A"
    pct = "?" if battery.remaining_pct is None else f"{battery.remaining_pct} %"
    return f"battery {v}  {a}  {pct}"
