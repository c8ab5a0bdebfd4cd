"""A pymavlink ground station against a `quetzal sitl` subprocess, for the SITL tests.

pymavlink is the independent reference here: it encodes, decodes and signs by the MAVLink 2
spec, so the firmware's link is checked against a third-party implementation.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

from pymavlink import mavutil

ROOT = Path(__file__).resolve().parents[2]
QUETZAL = [sys.executable, "-m", "quetzal.cli"]
MAV_CMD_COMPONENT_ARM_DISARM = 400


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Sitl:
    """`quetzal sitl` on a free loopback port, with a pymavlink connection listening for it."""

    def __init__(self, tmp_path: Path, *extra: str, key: bytes | None = None, scenario: str | None = None):
        self.port = free_udp_port()
        self.params = tmp_path / "params.json"
        if not self.params.exists():
            from quetzal.sitl.params_file import QUICK_START

            self.params.write_text(json.dumps({"params": QUICK_START}))
        args = [*QUETZAL, "sitl", *([scenario] if scenario else []), "--gcs", f"udp:127.0.0.1:{self.port}",
                "--params", str(self.params), *(() if "--verbose" in extra else ("--quiet",)),
                *(e for e in extra if e != "--verbose")]
        if key is not None:
            key_file = tmp_path / "key.hex"
            key_file.write_text(key.hex())
            args += ["--signing-key", str(key_file)]
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{self.port}", source_system=255,
                                               source_component=190)
        self.proc = subprocess.Popen(args, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})

    def heartbeat(self, timeout: float = 10.0):
        hb = self.conn.wait_heartbeat(timeout=timeout)
        assert hb is not None, f"no heartbeat from the SITL; its output:\n{self.stop()}"
        return hb

    def settle(self, seconds: float = 1.5) -> None:
        """Linked and still until the arming checks can pass (the quick-start parameters above)."""
        self.recv("NO_SUCH_MESSAGE", timeout=seconds)

    def send_gcs_heartbeat(self) -> None:
        self.conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def recv(self, kind: str, timeout: float = 3.0, keepalive: bool = True, condition=None):
        """The next message of a type (optionally matching condition), sending GCS heartbeats meanwhile."""
        end = time.monotonic() + timeout
        next_hb = 0.0
        while time.monotonic() < end:
            if keepalive and time.monotonic() >= next_hb:
                self.send_gcs_heartbeat()
                next_hb = time.monotonic() + 0.2
            msg = self.conn.recv_match(type=kind, blocking=True, timeout=0.05)
            if msg is not None and (condition is None or condition(msg)):
                return msg
        return None

    def command(self, command: int, *params: float, timeout: float = 3.0):
        p = list(params) + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(self.conn.target_system, 1, command, 0, *p)
        return self.recv("COMMAND_ACK", timeout, condition=lambda m: m.command == command)

    def stop(self) -> str:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        out = self.proc.stdout.read() if self.proc.stdout else ""
        self.conn.close()
        return out
