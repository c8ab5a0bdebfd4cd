"""Closed loop through the SITL and the ground link, end to end: pymavlink selects STABILIZED
with MAV_CMD_DO_SET_MODE, arms, flies a 10 deg roll step with MANUAL_CONTROL on the simulated
stand, reads it back from ATTITUDE, then falls silent and watches the link-loss failsafe."""

import math
import time

import pytest

pytest.importorskip("pymavlink")
from pymavlink import mavutil  # noqa: E402
from sitl_client import MAV_CMD_COMPONENT_ARM_DISARM, Sitl  # noqa: E402

ACCEPTED = mavutil.mavlink.MAV_RESULT_ACCEPTED
ARMED = mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
STABILIZED = 3  # QzFlightMode, docs/modes.md


def fly(s: Sitl, seconds: float, roll_stick: float, throttle: float = 0.4):
    """MANUAL_CONTROL at 20 Hz for `seconds`; returns the ATTITUDE roll angles seen, deg."""
    rolls, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        s.send_gcs_heartbeat()
        s.conn.mav.manual_control_send(s.conn.target_system, 0, int(roll_stick * 1000), int(throttle * 1000), 0, 0)
        m = s.conn.recv_match(type="ATTITUDE", blocking=True, timeout=0.05)
        if m is not None:
            rolls.append(math.degrees(m.roll))
    return rolls


def test_a_stabilized_roll_step_and_a_failsafe_through_the_link(tmp_path):
    s = Sitl(tmp_path)
    try:
        s.heartbeat()
        s.settle()
        ack = s.command(mavutil.mavlink.MAV_CMD_DO_SET_MODE, mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                        STABILIZED)
        assert ack is not None and ack.result == ACCEPTED
        ack = s.command(MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert ack is not None and ack.result == ACCEPTED
        hb = s.recv("HEARTBEAT", condition=lambda m: m.base_mode & ARMED)
        assert hb is not None and hb.custom_mode == STABILIZED
        # At idle the paper's unequal ESCs tip it onto a stop (no authority without thrust,
        # scenarios/stand-stabilized.toml); with thrust it levels.
        level = fly(s, 4.0, 0.0)
        assert level and abs(sum(level[-10:]) / 10) < 2.0, level[-10:]
        step = fly(s, 3.0, 1.0 / 3.0)  # a third of the stick: 10 deg of roll
        assert abs(sum(step[-10:]) / 10 - 10.0) < 2.0, step[-10:]
        # The ground goes silent: the supervisor disarms within the 0.5 s timeout (+ a heartbeat period).
        silent = time.monotonic()
        hb = s.recv("HEARTBEAT", timeout=3.0, keepalive=False, condition=lambda m: not m.base_mode & ARMED)
        assert hb is not None and time.monotonic() - silent < 2.0
    finally:
        s.stop()
