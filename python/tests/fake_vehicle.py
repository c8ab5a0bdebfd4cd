"""A small MAVLink vehicle for the ground-station tests, written straight on pymavlink.

It answers as the MAVLink spec's microservices say, independently of quetzal.link: HEARTBEAT
(MAV_TYPE_QUADROTOR, the armed bit), the parameter protocol (list, read by name or index, set
with a range check that echoes the unchanged value on refusal), COMMAND_LONG with COMMAND_ACK
(arm/disarm/kill, DO_MOTOR_TEST only disarmed, REQUEST_MESSAGE for AUTOPILOT_VERSION, anything
else UNSUPPORTED), MANUAL_CONTROL as throttle, and telemetry (ATTITUDE, SERVO_OUTPUT_RAW,
BATTERY_STATUS, STATUSTEXT). Knobs inject faults: lost packets, dropped parameter indices,
ignored first commands, signing.
"""

from __future__ import annotations

import math
import os
import socket
import struct
import threading
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

if mavutil.mavlink.WIRE_PROTOCOL_VERSION != "2.0":
    os.environ["MAVLINK20"] = "1"
    mavutil.set_dialect(mavutil.current_dialect)

ml = mavutil.mavlink
KILL = 21196


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


DEFAULT_PARAMS = {  # name: (value, MAV_PARAM_TYPE, min, max)
    "FS_TIMEOUT": (0.5, ml.MAV_PARAM_TYPE_REAL32, 0.1, 5.0),
    "MOT_TEST_MAX": (0.3, ml.MAV_PARAM_TYPE_REAL32, 0.0, 1.0),
    "FS_ACTION": (0, ml.MAV_PARAM_TYPE_INT32, 0, 1),
    "GYRO_BIAS_X": (0.0, ml.MAV_PARAM_TYPE_REAL32, -100.0, 100.0),
    "GYRO_BIAS_Y": (0.0, ml.MAV_PARAM_TYPE_REAL32, -100.0, 100.0),
    "TEL_ATT_HZ": (20, ml.MAV_PARAM_TYPE_INT32, 0, 200),
}


class FakeVehicle:
    def __init__(self, url: str, *, params=None, sysid=1, compid=1, heartbeat_hz=10.0, telemetry_hz=20.0,
                 lose_every=0, drop_param_indices=(), ignore_commands=0, signing_key=None, bytewise=False):
        self.conn = mavutil.mavlink_connection(url, source_system=sysid, source_component=compid)
        self.names = list((params or DEFAULT_PARAMS).keys())
        self.params = {k: list(v) for k, v in (params or DEFAULT_PARAMS).items()}
        self.heartbeat_hz, self.telemetry_hz = heartbeat_hz, telemetry_hz
        self.lose_every = lose_every
        self.drop_param_indices = set(drop_param_indices)
        self.ignore_commands = ignore_commands
        self.bytewise = bytewise
        self.armed = False
        self.killed = False
        self.throttle = 0.0
        self.motor_test = None          # (motor, throttle_pct, seconds)
        self.commands = []              # every COMMAND_LONG received (after signing checks)
        self.gcs_heartbeats = []
        self.manual = []
        self.received = threading.Condition()
        self._telemetry_count = 0
        self.sent_count = 0             # packets written to the socket
        self.lost_count = 0             # packets numbered but never written
        self._stop = threading.Event()
        if signing_key is not None:
            # Like the firmware: only heartbeats may come unsigned; state changes must be signed.
            self.conn.setup_signing(signing_key, sign_outgoing=True,
                                    allow_unsigned_callback=lambda mav, msg_id: msg_id == ml.MAVLINK_MSG_ID_HEARTBEAT)
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self.stop()
        self.conn.close()

    def stop(self) -> None:
        """Stops the vehicle after one last (never lost) heartbeat, so every loss lies between
        packets the ground received."""
        if not self._stop.is_set():
            self._stop.set()
            self._thread.join(timeout=2)
            self._heartbeat()

    def wait_for(self, predicate, timeout=3.0) -> bool:
        """Blocks until predicate() holds (checked whenever a message arrives)."""
        with self.received:
            return self.received.wait_for(predicate, timeout)

    # ---- sending
    def _send(self, msg, telemetry=False) -> None:
        if telemetry:
            self._telemetry_count += 1
            if self.lose_every and self._telemetry_count % self.lose_every == 0:
                self.conn.mav.seq = (self.conn.mav.seq + 1) % 256   # "sent" but lost on the way
                self.lost_count += 1
                return
        self.conn.mav.send(msg)
        self.sent_count += 1

    def _heartbeat(self) -> None:
        base = ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (ml.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        self._send(self.conn.mav.heartbeat_encode(ml.MAV_TYPE_QUADROTOR, ml.MAV_AUTOPILOT_GENERIC, base, 0,
                                                  ml.MAV_STATE_ACTIVE if self.armed else ml.MAV_STATE_STANDBY))

    def _telemetry(self, t: float) -> None:
        mav = self.conn.mav
        ms = int(t * 1000) & 0xFFFFFFFF
        self._send(mav.attitude_encode(ms, 0.1, -0.2, 0.3, 0.0, 0.0, 0.0), telemetry=True)
        pulse = [1000 + int(1000 * self.throttle) if self.armed else 1000] * 4
        if self.motor_test is not None:
            pulse[self.motor_test[0] - 1] = 1000 + int(10 * self.motor_test[1])
        self._send(mav.servo_output_raw_encode(ms * 1000, 0, *pulse, 0, 0, 0, 0), telemetry=True)
        cells = [3700, 3700, 3700] + [65535] * 7
        self._send(mav.battery_status_encode(0, ml.MAV_BATTERY_FUNCTION_ALL, ml.MAV_BATTERY_TYPE_LIPO, 2500,
                                             cells, 1500, -1, -1, 80), telemetry=True)

    def _param_value(self, name: str) -> None:
        value, ptype = self.params[name][0], self.params[name][1]
        wire = float(value)
        if self.bytewise and ptype == ml.MAV_PARAM_TYPE_INT32:
            wire = struct.unpack("<f", struct.pack("<i", int(value)))[0]
        self._send(self.conn.mav.param_value_encode(name.encode(), wire, ptype, len(self.names),
                                                    self.names.index(name)))

    def _ack(self, command: int, result: int) -> None:
        self._send(self.conn.mav.command_ack_encode(command, result))

    # ---- handling
    def _handle(self, m) -> None:
        kind = m.get_type()
        if kind == "HEARTBEAT":
            self.gcs_heartbeats.append(m)
        elif kind == "PARAM_REQUEST_LIST":
            dropped, self.drop_param_indices = self.drop_param_indices, set()   # lost only the first time
            for i, name in enumerate(self.names):
                if i not in dropped:
                    self._param_value(name)
        elif kind == "PARAM_REQUEST_READ":
            if m.param_index >= 0:
                if m.param_index < len(self.names):
                    self._param_value(self.names[m.param_index])
            elif m.param_id in self.params:
                self._param_value(m.param_id)
        elif kind == "PARAM_SET" and m.param_id in self.params:
            entry = self.params[m.param_id]
            value = m.param_value
            if entry[1] == ml.MAV_PARAM_TYPE_INT32 and self.bytewise:
                value = struct.unpack("<i", struct.pack("<f", value))[0]
            whole = entry[1] != ml.MAV_PARAM_TYPE_INT32 or float(value).is_integer()
            if math.isfinite(value) and entry[2] <= value <= entry[3] and whole:
                entry[0] = value
            self._param_value(m.param_id)
        elif kind == "COMMAND_LONG":
            self._command(m)
        elif kind == "MANUAL_CONTROL":
            self.manual.append(m)
            self.throttle = m.z / 1000.0

    def _command(self, m) -> None:
        self.commands.append(m)
        if self.ignore_commands > 0:
            self.ignore_commands -= 1
            return
        if m.command == ml.MAV_CMD_COMPONENT_ARM_DISARM:
            if m.param1 == 1:
                self.armed, self.killed = True, False
                self._send(self.conn.mav.statustext_encode(ml.MAV_SEVERITY_INFO, b"Armed"))
            else:
                self.armed = False
                self.killed = m.param2 == KILL
            self._ack(m.command, ml.MAV_RESULT_ACCEPTED)
        elif m.command == ml.MAV_CMD_DO_MOTOR_TEST:
            if self.armed or not 1 <= m.param1 <= 4:
                self._send(self.conn.mav.statustext_encode(ml.MAV_SEVERITY_WARNING, b"Motor test refused: armed"))
                self._ack(m.command, ml.MAV_RESULT_DENIED)
            else:
                self.motor_test = (int(m.param1), m.param3, m.param4)
                self._ack(m.command, ml.MAV_RESULT_ACCEPTED)
        elif m.command == ml.MAV_CMD_REQUEST_MESSAGE and m.param1 == ml.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            self._ack(m.command, ml.MAV_RESULT_ACCEPTED)
            caps = ml.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | ml.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT | (
                ml.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE if self.bytewise
                else ml.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST)
            self._send(self.conn.mav.autopilot_version_encode(caps, 1, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8,
                                                              0, 0, 0))
        else:
            self._ack(m.command, ml.MAV_RESULT_UNSUPPORTED)

    def _loop(self) -> None:
        start = time.monotonic()
        next_hb = next_tel = start
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hb:
                self._heartbeat()
                next_hb = now + 1.0 / self.heartbeat_hz
            if self.telemetry_hz and now >= next_tel:
                self._telemetry(now - start)
                next_tel = now + 1.0 / self.telemetry_hz
            if not self.conn.select(0.005):
                continue
            while (m := self.conn.recv_msg()) is not None:
                if m.get_type() != "BAD_DATA":
                    self._handle(m)
                    with self.received:
                        self.received.notify_all()


class VehicleLink:
    """A fake vehicle and a started quetzal link to it over loopback UDP, both closed on exit.

    ``gcs_listens``: the ground binds udp:127.0.0.1:PORT and the vehicle sends there (the SITL
    arrangement); otherwise the vehicle listens and the ground uses udpout.
    """

    def __init__(self, gcs_listens=True, link_kw=None, **vehicle_kw):
        self.port = free_udp_port()
        self.gcs_listens = gcs_listens
        self.link_kw = link_kw or {}
        self.vehicle_kw = vehicle_kw

    def __enter__(self):
        from quetzal.link import open_link

        here = f"127.0.0.1:{self.port}"
        if self.gcs_listens:
            self.link = open_link(f"udp:{here}", **self.link_kw)
            self.vehicle = FakeVehicle(f"udpout:{here}", **self.vehicle_kw).__enter__()
        else:
            self.vehicle = FakeVehicle(f"udpin:{here}", **self.vehicle_kw).__enter__()
            self.link = open_link(f"udpout:{here}", **self.link_kw)
        return self.vehicle, self.link

    def __exit__(self, *exc):
        self.link.close()
        self.vehicle.__exit__(*exc)


def eventually(predicate, timeout=3.0, step=0.01) -> bool:
    """Polls ``predicate`` until it holds or ``timeout`` s pass (for state another thread changes)."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(step)
    return True
