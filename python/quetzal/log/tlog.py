"""A .tlog into arrays: attitude, ESC pulses, battery, and the link's events.

A tlog is what QGC, MAVProxy and ``quetzal gcs`` record: each packet preceded by its arrival
time, 8 bytes big-endian microseconds since 1970. pymavlink reads it; this module only sorts the
messages into numpy arrays (times in s from the first packet) and finds the events worth a
mark on the plot: arming, disarming, status texts, heartbeat gaps and lost packets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["TlogError", "TlogData", "read_tlog", "HEARTBEAT_GAP_S"]

HEARTBEAT_GAP_S = 2.0             # a vehicle heartbeat missing this long counts as a link drop
UINT16_MAX = 65535


class TlogError(ValueError):
    """The file cannot be read as a tlog; the message is one line."""


@dataclass(frozen=True)
class TlogData:
    path: str
    start_unix_s: float
    duration_s: float
    messages: int
    bad_packets: int
    attitude_t: np.ndarray        # (N,) s
    attitude_deg: np.ndarray      # (N, 3) roll, pitch, yaw
    esc_t: np.ndarray
    esc_us: np.ndarray            # (M, 4) SERVO_OUTPUT_RAW servo1..4
    battery_t: np.ndarray
    battery_v: np.ndarray         # NaN where unknown
    battery_a: np.ndarray
    loss_t: np.ndarray            # times of packets that followed a gap in the sequence numbers
    loss_n: np.ndarray            # packets missing before each of those
    events: list = field(default_factory=list)   # (t, kind, text); kind: arm, disarm, text, link


def _arr(rows, width=None) -> np.ndarray:
    if width is None:
        return np.asarray(rows, dtype=float).reshape(-1)
    return np.asarray(rows, dtype=float).reshape(-1, width)


def read_tlog(path: str | Path) -> TlogData:
    from quetzal.link.mav import mavutil

    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise TlogError(f"cannot read {str(path)!r}: {exc.strerror or exc}") from None
    if size == 0:
        raise TlogError(f"{path}: the file is empty")
    mu = mavutil()
    try:
        log = mu.mavlogfile(str(path), robust_parsing=True)
    except OSError as exc:
        raise TlogError(f"cannot read {str(path)!r}: {exc.strerror or exc}") from None
    att, esc, bat, loss_t, loss_n, events = [], [], [], [], [], []
    times = []
    bad = 0
    vehicle = None
    last_seq: dict = {}
    last_hb = None
    armed = None
    try:
        while True:
            try:
                msg = log.recv_msg()
            except Exception:  # noqa: BLE001 - pymavlink raises bare errors on truncated packets
                bad += 1
                break
            if msg is None:
                break
            name = msg.get_type()
            if name == "BAD_DATA" or msg.get_msgId() < 0:
                bad += 1
                continue
            t = float(msg._timestamp)
            times.append(t)
            src = (msg.get_srcSystem(), msg.get_srcComponent())
            if name == "HEARTBEAT" and log.probably_vehicle_heartbeat(msg):
                vehicle = vehicle or src
                if src == vehicle:
                    if last_hb is not None and t - last_hb > HEARTBEAT_GAP_S:
                        events.append((last_hb, "link", f"no heartbeat for {t - last_hb:.1f} s"))
                    last_hb = t
                    now_armed = bool(msg.base_mode & mu.mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
                    if armed is not None and now_armed != armed:
                        events.append((t, "arm" if now_armed else "disarm", "armed" if now_armed else "disarmed"))
                    armed = now_armed
            if src == vehicle or (vehicle is None and name != "HEARTBEAT"):
                prev = last_seq.get(src)
                gap = (msg.get_seq() - prev - 1) % 256 if prev is not None else 0
                if 0 < gap < 128:
                    loss_t.append(t)
                    loss_n.append(gap)
                last_seq[src] = msg.get_seq()
            if name == "ATTITUDE":
                att.append((t, math.degrees(msg.roll), math.degrees(msg.pitch), math.degrees(msg.yaw)))
            elif name == "SERVO_OUTPUT_RAW":
                esc.append((t, msg.servo1_raw, msg.servo2_raw, msg.servo3_raw, msg.servo4_raw))
            elif name == "BATTERY_STATUS":
                cells = [v for v in msg.voltages if v != UINT16_MAX]
                bat.append((t, sum(cells) / 1000.0 if cells else math.nan,
                            msg.current_battery / 100.0 if msg.current_battery >= 0 else math.nan))
            elif name == "STATUSTEXT":
                events.append((t, "text", msg.text))
    finally:
        log.close()
    if not times:
        raise TlogError(f"{path}: no MAVLink packets in it (not a .tlog, or corrupt)")
    t0 = min(times)
    rel = lambda rows, w: _arr(rows, w) - np.r_[t0, np.zeros(w - 1)] if rows else np.empty((0, w))  # noqa: E731
    a, e, b = rel(att, 4), rel(esc, 5), rel(bat, 3)
    return TlogData(str(path), t0, max(times) - t0, len(times), bad, a[:, 0], a[:, 1:], e[:, 0], e[:, 1:],
                    b[:, 0], b[:, 1], b[:, 2], _arr(loss_t) - t0, _arr(loss_n),
                    sorted((t - t0, kind, text) for t, kind, text in events))
