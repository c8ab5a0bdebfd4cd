"""Garbage before a frame, against `quetzal sitl` with pymavlink as the ground station.

The attack these pin down: the datagram FD FF (a MAVLink 2 frame start claiming a 255-byte
payload) sent just before a KILL made the firmware's one shared parser swallow the KILL as
payload: still armed in 10 of 10 trials, signing on or off, and 39 of 40 parameter reads lost the
same way. The firmware now parses each UDP datagram on its own and, on a serial line, rescans the
bytes of any frame that fails a check (docs/link.md, "Framing").
"""

import socket
import subprocess
import time

import pytest

pytest.importorskip("pymavlink")
from pymavlink import mavutil  # noqa: E402
from sitl_client import MAV_CMD_COMPONENT_ARM_DISARM, QUETZAL, Sitl  # noqa: E402

ACCEPTED = mavutil.mavlink.MAV_RESULT_ACCEPTED
ARMED = mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
FORCE = 21196.0
FD_FF = b"\xfd\xff"


def _arm(conn, recv) -> None:
    conn.mav.command_long_send(conn.target_system, 1, MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    ack = recv("COMMAND_ACK", condition=lambda m: m.command == MAV_CMD_COMPONENT_ARM_DISARM)
    assert ack is not None and ack.result == ACCEPTED
    assert recv("HEARTBEAT", condition=lambda m: m.base_mode & ARMED) is not None


def _kill(conn) -> None:
    conn.mav.command_long_send(conn.target_system, 1, MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, FORCE, 0, 0, 0, 0, 0)


def _disarmed_within(recv, seconds: float) -> bool:
    return recv("HEARTBEAT", timeout=seconds, condition=lambda m: not m.base_mode & ARMED) is not None


@pytest.mark.parametrize("signed", [False, True])
@pytest.mark.parametrize("sender", ["another socket", "the ground station's socket"])
def test_two_bytes_before_a_kill_over_udp_do_not_cancel_it(tmp_path, signed, sender):
    key = bytes(range(1, 33)) if signed else None
    s = Sitl(tmp_path, key=key)
    attacker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.heartbeat()  # first: pymavlink's connection switches to MAVLink 2 on it, with fresh signing state
        if signed:
            s.conn.setup_signing(key, sign_outgoing=True)
        s.settle()
        for trial in range(3):
            _arm(s.conn, s.recv)
            if sender == "another socket":
                attacker.sendto(FD_FF, next(iter(s.conn.clients)))  # the vehicle's address
            else:
                s.conn.write(FD_FF)
            _kill(s.conn)
            assert _disarmed_within(s.recv, 1.0), f"trial {trial}: still armed after FD FF + KILL"
            assert s.recv("STATUSTEXT", timeout=1.0, condition=lambda m: "kill" in m.text.lower()) is not None
    finally:
        attacker.close()
        s.stop()


def test_parameter_reads_behind_two_bytes_of_garbage_are_all_answered(tmp_path):
    s = Sitl(tmp_path)
    try:
        s.heartbeat()
        answered = 0
        for index in range(40):
            s.conn.write(FD_FF)
            s.conn.mav.param_request_read_send(s.conn.target_system, 1, b"", index)
            answered += s.recv("PARAM_VALUE", timeout=1.0, condition=lambda m, i=index: m.param_index == i) is not None
        assert answered == 40
    finally:
        s.stop()


def test_two_bytes_before_a_kill_on_the_serial_link_do_not_cancel_it(tmp_path):
    import json

    from quetzal.sitl.params_file import QUICK_START

    link = tmp_path / "ttyQZ"
    params = tmp_path / "p.json"
    params.write_text(json.dumps({"params": QUICK_START}))
    proc = subprocess.Popen([*QUETZAL, "sitl", "--serial", "--serial-link", str(link), "--params", str(params),
                             "--quiet"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        end = time.monotonic() + 10
        while not link.exists() and time.monotonic() < end and proc.poll() is None:
            time.sleep(0.05)
        assert link.exists(), "no serial link appeared"
        conn = mavutil.mavlink_connection(str(link), baud=57600, source_system=255, source_component=190)

        def recv(kind, timeout=3.0, condition=None):
            stop, next_hb = time.monotonic() + timeout, 0.0
            while time.monotonic() < stop:
                if time.monotonic() >= next_hb:
                    conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID,
                                            0, 0, 0)
                    next_hb = time.monotonic() + 0.2
                m = conn.recv_match(type=kind, blocking=True, timeout=0.05)
                if m is not None and (condition is None or condition(m)):
                    return m
            return None

        try:
            assert conn.wait_heartbeat(timeout=10) is not None
            recv("NO_SUCH_MESSAGE", timeout=1.5)  # linked and still: the arming checks pass
            for trial in range(3):
                _arm(conn, recv)
                conn.write(FD_FF)
                _kill(conn)
                assert _disarmed_within(recv, 1.0), f"trial {trial}: still armed after FD FF + KILL"
        finally:
            conn.close()
    finally:
        proc.terminate()
        proc.communicate(timeout=10)
