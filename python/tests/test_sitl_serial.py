"""`quetzal sitl --serial`: the XBee-like pseudo-terminal carries the same MAVLink link."""

import os
import subprocess
import time

import pytest

pytest.importorskip("pymavlink")
from pymavlink import mavutil  # noqa: E402
from sitl_client import QUETZAL  # noqa: E402


def test_a_serial_ground_station_gets_heartbeats_and_parameters(tmp_path):
    link = tmp_path / "ttyQZ"
    proc = subprocess.Popen([*QUETZAL, "sitl", "--serial", "--serial-link", str(link), "--baud", "57600",
                             "--params", str(tmp_path / "p.json"), "--quiet"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        end = time.monotonic() + 10
        while not link.exists() and time.monotonic() < end and proc.poll() is None:
            time.sleep(0.05)
        assert link.exists(), proc.stdout.read() if proc.poll() is not None else "no serial link appeared"
        conn = mavutil.mavlink_connection(str(link), baud=57600, source_system=255)
        try:
            hb = conn.wait_heartbeat(timeout=10)
            assert hb is not None and hb.type == mavutil.mavlink.MAV_TYPE_QUADROTOR
            conn.mav.param_request_read_send(conn.target_system, 1, b"", 0)
            p = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=5)
            assert p is not None and p.param_index == 0
        finally:
            conn.close()
    finally:
        proc.terminate()
        out, _ = proc.communicate(timeout=10)
    assert proc.returncode == 0, out
    assert "stopped (SIGTERM)" in out
    assert not os.path.lexists(link), "the serial link symlink was left behind"
