"""What ground stations ask and used to get no answer to (issue 15), against `quetzal sitl` with
pymavlink: a mission upload and a clear (MISSION_ACK), a mission item request, PING, TIMESYNC, the
home position, and the MISSION_INT capability MAVSDK looks for before it asks about missions."""

import time

import pytest

pytest.importorskip("pymavlink")
from pymavlink import mavutil  # noqa: E402
from sitl_client import Sitl  # noqa: E402

ml = mavutil.mavlink


@pytest.fixture
def sitl(tmp_path):
    s = Sitl(tmp_path)
    s.heartbeat()
    yield s
    s.stop()


def test_a_mission_upload_is_refused_honestly_and_a_clear_accepted(sitl):
    sitl.conn.mav.mission_count_send(sitl.conn.target_system, 1, 3, ml.MAV_MISSION_TYPE_MISSION)
    ack = sitl.recv("MISSION_ACK")
    assert ack is not None and ack.type == ml.MAV_MISSION_UNSUPPORTED
    sitl.conn.mav.mission_clear_all_send(sitl.conn.target_system, 1, ml.MAV_MISSION_TYPE_MISSION)
    ack = sitl.recv("MISSION_ACK")
    assert ack is not None and ack.type == ml.MAV_MISSION_ACCEPTED
    sitl.conn.mav.mission_request_list_send(sitl.conn.target_system, 1, ml.MAV_MISSION_TYPE_MISSION)
    count = sitl.recv("MISSION_COUNT")
    assert count is not None and count.count == 0
    sitl.conn.mav.mission_request_int_send(sitl.conn.target_system, 1, 0, ml.MAV_MISSION_TYPE_MISSION)
    ack = sitl.recv("MISSION_ACK")
    assert ack is not None and ack.type == ml.MAV_MISSION_INVALID_SEQUENCE


def test_ping_and_timesync_are_answered(sitl):
    sent = int(time.time() * 1e6)
    sitl.conn.mav.ping_send(sent, 42, 0, 0)
    pong = sitl.recv("PING", condition=lambda m: m.seq == 42)
    assert pong is not None and pong.time_usec == sent and pong.target_system == 255
    sitl.conn.mav.timesync_send(0, 123456789)
    ts = sitl.recv("TIMESYNC", condition=lambda m: m.tc1 != 0)
    assert ts is not None and ts.ts1 == 123456789 and ts.tc1 > 0  # the vehicle's time since boot, ns


def test_home_position_is_refused_at_once_and_mission_int_is_a_capability(sitl):
    for cmd, p1 in ((ml.MAV_CMD_GET_HOME_POSITION, 0), (ml.MAV_CMD_REQUEST_MESSAGE, ml.MAVLINK_MSG_ID_HOME_POSITION)):
        ack = sitl.command(cmd, p1, timeout=1.0)
        assert ack is not None and ack.result in (ml.MAV_RESULT_UNSUPPORTED, ml.MAV_RESULT_DENIED)
    ack = sitl.command(ml.MAV_CMD_REQUEST_MESSAGE, ml.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert ack is not None and ack.result == ml.MAV_RESULT_ACCEPTED
    version = sitl.recv("AUTOPILOT_VERSION")
    assert version is not None and version.capabilities & ml.MAV_PROTOCOL_CAPABILITY_MISSION_INT


def test_the_prearm_bit_turns_healthy_when_the_vehicle_would_arm(sitl):
    """MAVSDK's is_armable reads SYS_STATUS's PREARM_CHECK health bit; it stayed False even when
    every arming check passed. It is set exactly when an arm would be granted, and said in words."""
    prearm = ml.MAV_SYS_STATUS_PREARM_CHECK
    status = sitl.recv("SYS_STATUS", condition=lambda m: m.onboard_control_sensors_health & prearm, timeout=8.0)
    assert status is not None and status.onboard_control_sensors_present & prearm
    ack = sitl.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack is not None and ack.result == ml.MAV_RESULT_ACCEPTED  # the bit meant it
