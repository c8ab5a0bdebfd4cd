"""The ARM build of the flight firmware on QEMU's Cortex-M4F board, driven over MAVLink on its UART.

firmware/port/qemu-m4/run-flight.sh puts UART0 on a TCP server socket; pymavlink, the independent
decoder, talks to it as a ground station would. Skipped without qemu-system-arm or the image
(QZ_ARM_BUILD, default build/arm), unless QZ_REQUIRE_ARM=1 (make test), which makes that a failure.
"""

from __future__ import annotations

import random
import struct
import time
import zlib
from pathlib import Path

import pytest

pytest.importorskip("pymavlink")
from pymavlink import mavutil  # noqa: E402

from quetzal.hil.board import BoardError, QemuProcess  # noqa: E402

# The SITL tests' quick arming: the estimator converges in 0.5 s, finds the gyro bias in 0.3 s.
from quetzal.sitl.params_file import QUICK_START  # noqa: E402

ARM_DISARM = mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM
KILL_MAGIC = 21196  # param2 of a disarm that stops the motors whatever the state (docs/link.md)
ACCEPTED = mavutil.mavlink.MAV_RESULT_ACCEPTED
ARMED = mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
REAL32 = mavutil.mavlink.MAV_PARAM_TYPE_REAL32
STOP_PULSE_US = 1000  # 5 % duty of the paper's 50 Hz ESC frame (Table 2)


class Flight:
    """The image under QEMU (quetzal.hil.board.QemuProcess) with a pymavlink connection to its
    UART; stop() always ends QEMU."""

    def __init__(self, image: Path, workdir: Path, params: str = "params.bin"):
        self.conn = None
        try:
            self.qemu = QemuProcess(image, workdir, params)
        except BoardError as e:
            pytest.fail(str(e))
        try:
            self.conn = mavutil.mavlink_connection(f"tcp:127.0.0.1:{self.qemu.ports[0]}", source_system=255,
                                                   source_component=190)
        except BaseException:
            self.qemu.end()
            raise

    def log(self) -> str:
        return self.qemu.log()

    def stop(self) -> None:
        if self.conn is not None:
            self.conn.close()
            self.conn = None
        self.qemu.end()

    # ---------------------------------------------------------------- the ground's side
    def recv(self, kind, timeout: float = 3.0, condition=None):
        """The next message of a type (and condition), sending GCS heartbeats meanwhile (the
        arming checks want the ground link up)."""
        end = time.monotonic() + timeout
        next_hb = 0.0
        while time.monotonic() < end:
            if time.monotonic() >= next_hb:
                self.conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID,
                                             0, 0, 0)
                next_hb = time.monotonic() + 0.2
            m = self.conn.recv_match(type=kind, blocking=True, timeout=0.05)
            if m is not None and m.get_srcSystem() == 1 and (condition is None or condition(m)):
                return m
        return None

    def param_read(self, name: str, timeout: float = 3.0):
        for _ in range(3):  # a request may be lost in the parser resynchronising after garbage
            self.conn.mav.param_request_read_send(1, 1, name.encode(), -1)
            m = self.recv("PARAM_VALUE", timeout / 3, condition=lambda m: m.param_id == name)
            if m is not None:
                return m
        return None

    def param_set(self, name: str, value: float):
        self.conn.mav.param_set_send(1, 1, name.encode(), value, REAL32)
        return self.recv("PARAM_VALUE", condition=lambda m: m.param_id == name)

    def command(self, cmd: int, *params: float, timeout: float = 3.0):
        p = list(params) + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(1, 1, cmd, 0, *p)
        return self.recv("COMMAND_ACK", timeout, condition=lambda m: m.command == cmd)


@pytest.fixture
def flight(flight_image, tmp_path):
    f = Flight(flight_image, tmp_path)
    yield f
    f.stop()


def pulses(m) -> list[int]:
    return [m.servo1_raw, m.servo2_raw, m.servo3_raw, m.servo4_raw]


def test_the_board_reports_heartbeat_attitude_and_status(flight):
    hb = flight.recv("HEARTBEAT", timeout=5.0)
    assert hb is not None, flight.log()
    assert hb.get_srcComponent() == 1
    assert hb.type == mavutil.mavlink.MAV_TYPE_QUADROTOR
    assert hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_GENERIC
    assert not hb.base_mode & ARMED
    assert flight.recv("SYS_STATUS") is not None
    # Sensors of a level vehicle at rest: the estimate settles level (2 tau_acc of the defaults).
    att = flight.recv("ATTITUDE", timeout=8.0, condition=lambda m: m.time_boot_ms > 4000)
    assert att is not None
    assert abs(att.roll) < 0.02 and abs(att.pitch) < 0.02, (att.roll, att.pitch)


def test_parameters_read_set_and_a_refused_set_echoes_the_old_value(flight):
    old = flight.param_read("FS_LINK_TIMEOUT")
    assert old is not None, flight.log()
    assert old.param_value == pytest.approx(3.0)  # docs/parameters.md: the ground-station failsafe after 3 s
    echo = flight.param_set("FS_LINK_TIMEOUT", 0.75)
    assert echo is not None and echo.param_value == pytest.approx(0.75)
    refused = flight.param_set("FS_LINK_TIMEOUT", 1e9)
    assert refused is not None and refused.param_value == pytest.approx(0.75)
    assert flight.param_read("FS_LINK_TIMEOUT").param_value == pytest.approx(0.75)


def test_garbage_then_arm_throttle_raises_the_pulses_and_kill_stops_them(flight):
    assert flight.recv("HEARTBEAT", timeout=5.0) is not None, flight.log()
    flight.conn.write(random.Random(20240611).randbytes(2048))
    assert flight.param_read("EST_TAU_ACC") is not None, "no answer after 2 KB of garbage"
    for name, value in QUICK_START.items():
        echo = flight.param_set(name, value)
        assert echo is not None and echo.param_value == pytest.approx(value), name
    idle = flight.recv("SERVO_OUTPUT_RAW")
    assert pulses(idle) == [STOP_PULSE_US] * 4

    ack = None
    end = time.monotonic() + 15.0
    while time.monotonic() < end and (ack is None or ack.result != ACCEPTED):
        flight.recv("NO_SUCH_MESSAGE", timeout=0.3)  # the checks want a still, converged estimate
        ack = flight.command(ARM_DISARM, 1)
    assert ack is not None and ack.result == ACCEPTED, f"never armed:\n{flight.log()}"

    def throttle_up(m):
        flight.conn.mav.manual_control_send(1, 0, 0, 500, 0, 0)
        return min(pulses(m)) > STOP_PULSE_US + 50

    flight.conn.mav.manual_control_send(1, 0, 0, 500, 0, 0)
    assert flight.recv("SERVO_OUTPUT_RAW", condition=throttle_up) is not None, "the pulses never rose"

    ack = flight.command(ARM_DISARM, 0, KILL_MAGIC)
    assert ack is not None and ack.result == ACCEPTED
    stopped = flight.recv("SERVO_OUTPUT_RAW", condition=lambda m: pulses(m) == [STOP_PULSE_US] * 4)
    assert stopped is not None, "the kill left a motor running"
    assert flight.recv("HEARTBEAT", condition=lambda m: not m.base_mode & ARMED) is not None


def read_image(path: Path) -> dict[str, float]:
    """The parameter image by its documented layout (qz_params.h), not by the firmware's reader."""
    data = path.read_bytes()
    magic, version, _reserved, count = struct.unpack_from("<4sBBH", data, 0)
    assert magic == b"QZPI" and version == 1
    end = 8 + 20 * count
    assert len(data) == end + 4
    assert struct.unpack_from("<I", data, end)[0] == zlib.crc32(data[:end])
    records = (struct.unpack_from("<16sf", data, 8 + 20 * i) for i in range(count))
    return {name.rstrip(b"\0").decode(): value for name, value in records}


def test_a_parameter_set_survives_a_restart(flight_image, tmp_path):
    first = Flight(flight_image, tmp_path)
    try:
        echo = first.param_set("FS_LINK_TIMEOUT", 1.25)
        assert echo is not None and echo.param_value == pytest.approx(1.25), first.log()
    finally:
        first.stop()
    assert read_image(tmp_path / "params.bin")["FS_LINK_TIMEOUT"] == pytest.approx(1.25)
    assert not (tmp_path / "params.bin.tmp").exists()

    second = Flight(flight_image, tmp_path)
    try:
        assert "params.bin: loaded" in second.log()
        m = second.param_read("FS_LINK_TIMEOUT")
        assert m is not None and m.param_value == pytest.approx(1.25)
    finally:
        second.stop()
