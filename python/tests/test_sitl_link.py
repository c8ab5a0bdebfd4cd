"""`quetzal sitl` against pymavlink over loopback UDP: the issue's compatibility checks.

Heartbeat, the full parameter list, a set with range rejection, arm with ACK, MANUAL_CONTROL
throttle moving SERVO_OUTPUT_RAW, disarm, link-loss failsafe, and signing.
"""

import time

import pytest

pytest.importorskip("pymavlink")
from pymavlink import mavutil  # noqa: E402
from sitl_client import MAV_CMD_COMPONENT_ARM_DISARM, Sitl  # noqa: E402

ACCEPTED = mavutil.mavlink.MAV_RESULT_ACCEPTED
ARMED = mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED


@pytest.fixture
def sitl(tmp_path):
    s = Sitl(tmp_path)
    yield s
    s.stop()


def fetch_params(s: Sitl, timeout: float = 15.0) -> dict:
    s.conn.mav.param_request_list_send(s.conn.target_system, 1)
    values, count = {}, None
    end = time.monotonic() + timeout
    while time.monotonic() < end and (count is None or len(values) < count):
        m = s.recv("PARAM_VALUE", timeout=1.0)
        if m is not None:
            count = m.param_count
            values[m.param_index] = (m.param_id, m.param_value)
    return {name: v for name, v in values.values()}, count


def stopped_pulses(s: Sitl):
    m = s.recv("SERVO_OUTPUT_RAW")
    return [m.servo1_raw, m.servo2_raw, m.servo3_raw, m.servo4_raw]


def test_heartbeat_identifies_a_generic_quadrotor(sitl):
    hb = sitl.heartbeat()
    assert hb.type == mavutil.mavlink.MAV_TYPE_QUADROTOR
    assert hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_GENERIC
    assert hb.get_srcComponent() == 1
    assert not hb.base_mode & ARMED


def test_parameter_list_is_complete_and_a_bad_set_echoes_the_old_value(sitl):
    from quetzal.core import lib

    sitl.heartbeat()
    params, count = fetch_params(sitl)
    assert count == lib.qz_params_count()
    assert len(params) == count
    name = "FS_LINK_TIMEOUT" if "FS_LINK_TIMEOUT" in params else sorted(params)[0]
    old = params[name]
    sitl.conn.mav.param_set_send(sitl.conn.target_system, 1, name.encode(), 1e9,
                                 mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
    echo = sitl.recv("PARAM_VALUE", condition=lambda m: m.param_id == name)
    assert echo is not None and echo.param_value == pytest.approx(old)


def test_arm_throttle_moves_the_esc_pulses_then_disarm_stops_them(sitl):
    sitl.heartbeat()
    sitl.settle()
    idle = stopped_pulses(sitl)
    ack = sitl.command(MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack is not None and ack.result == ACCEPTED
    assert sitl.recv("HEARTBEAT", condition=lambda m: m.base_mode & ARMED) is not None
    for _ in range(10):
        sitl.conn.mav.manual_control_send(sitl.conn.target_system, 0, 0, 500, 0, 0)
        time.sleep(0.05)
    moved = sitl.recv("SERVO_OUTPUT_RAW", condition=lambda m: m.servo1_raw > idle[0] + 50)
    assert moved is not None, "half throttle never raised the ESC pulses"
    ack = sitl.command(MAV_CMD_COMPONENT_ARM_DISARM, 0)
    assert ack is not None and ack.result == ACCEPTED
    assert sitl.recv("SERVO_OUTPUT_RAW", condition=lambda m: m.servo1_raw == idle[0]) is not None


def _disarmed_after(sitl, since: float, limit_s: float, keep_heartbeat: bool):
    """Seconds from `since` to the first disarmed HEARTBEAT, and the STATUSTEXTs seen; None if
    still armed after limit_s. keep_heartbeat: the ground station's 1 Hz heartbeat goes on."""
    texts, next_hb = [], since + 1.0
    while time.monotonic() - since < limit_s:
        if keep_heartbeat and time.monotonic() >= next_hb:
            sitl.send_gcs_heartbeat()
            next_hb += 1.0
        m = sitl.conn.recv_match(type=["HEARTBEAT", "STATUSTEXT"], blocking=True, timeout=0.05)
        if m is not None and m.get_type() == "STATUSTEXT":
            texts.append(m.text)
        elif m is not None and not m.base_mode & ARMED:
            end = time.monotonic() + 0.5  # the failsafe's text can follow its heartbeat
            while time.monotonic() < end:
                t = sitl.conn.recv_match(type="STATUSTEXT", blocking=True, timeout=0.05)
                if t is not None:
                    texts.append(t.text)
            return time.monotonic() - since - 0.5, texts
    return None, texts


def test_a_1_hz_ground_heartbeat_alone_keeps_it_armed(sitl):
    """MAVProxy, MAVSDK and QGroundControl send their heartbeat at 1 Hz and no MANUAL_CONTROL: the
    old 0.5 s link timeout disarmed every vehicle they armed within half a second."""
    sitl.heartbeat()
    sitl.settle()
    ack = sitl.command(MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack is not None and ack.result == ACCEPTED
    disarmed, texts = _disarmed_after(sitl, time.monotonic(), 4.0, keep_heartbeat=True)
    assert disarmed is None, f"disarmed after {disarmed:.2f} s with a 1 Hz heartbeat: {texts}"


def test_ground_station_loss_disarms_within_its_timeout(sitl):
    sitl.heartbeat()
    sitl.settle()
    ack = sitl.command(MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack is not None and ack.result == ACCEPTED
    disarmed, texts = _disarmed_after(sitl, time.monotonic(), 6.0, keep_heartbeat=False)
    assert disarmed is not None, "still armed 6 s after the ground station went silent"
    # FS_LINK_TIMEOUT (3 s) after the last heartbeat (sent up to 0.2 s before the silence began),
    # plus up to one 1 Hz vehicle heartbeat before it shows, plus slack
    assert 2.5 < disarmed < 3.0 + 1.0 + 0.5, disarmed
    assert any("no ground link" in t for t in texts), texts


def test_pilot_command_loss_disarms_within_half_a_second(sitl):
    """The paper's speed command (MANUAL_CONTROL) keeps its fast stop: when the stream stops, the
    vehicle disarms 0.5 s later, while the ground station's heartbeat goes on."""
    sitl.heartbeat()
    sitl.settle()
    ack = sitl.command(MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack is not None and ack.result == ACCEPTED
    for _ in range(10):  # a stream at 20 Hz
        sitl.conn.mav.manual_control_send(sitl.conn.target_system, 0, 0, 300, 0, 0)
        time.sleep(0.05)
    disarmed, texts = _disarmed_after(sitl, time.monotonic(), 3.0, keep_heartbeat=True)
    assert disarmed is not None, "still armed 3 s after MANUAL_CONTROL stopped"
    # the 0.5 s timeout, plus up to one 1 Hz vehicle heartbeat before it shows, plus slack
    assert disarmed < 0.5 + 1.0 + 0.5, disarmed
    assert any("pilot commands lost" in t for t in texts), texts


def test_signing_rejects_an_unsigned_arm_and_accepts_a_signed_one(tmp_path):
    key = bytes(range(32))
    s = Sitl(tmp_path, key=key)
    try:
        s.conn.setup_signing(key, sign_outgoing=False)
        s.heartbeat()
        s.settle()
        ack = s.command(MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout=1.5)
        assert ack is None or ack.result != ACCEPTED
        assert s.recv("HEARTBEAT", timeout=1.5, condition=lambda m: m.base_mode & ARMED) is None
        s.conn.mav.signing.sign_outgoing = True
        s.recv("SYS_STATUS")  # signed heartbeats: the ground link, as the firmware counts it under signing
        ack = s.command(MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert ack is not None and ack.result == ACCEPTED
    finally:
        s.stop()


def test_a_px4_hold_is_refused_and_a_chosen_mode_shows_before_arming(sitl):
    """MAVSDK's hold() sends DO_SET_MODE with PX4's main mode 4 (AUTO) and sub-mode 3 (LOITER); 4 is
    also our RATE, and it used to be ACCEPTED and fly acro. HEARTBEAT's custom_mode stayed 0 while
    disarmed, so a mode chosen before arming could not be confirmed."""
    custom = mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    sitl.heartbeat()
    sitl.conn.mav.command_long_send(sitl.conn.target_system, 1, mavutil.mavlink.MAV_CMD_DO_SET_MODE, 0,
                                    custom, 4, 3, 0, 0, 0, 0)
    texts, hold, end = [], None, time.monotonic() + 3.0
    while hold is None and time.monotonic() < end:  # the vehicle's own text goes out before the ACK
        m = sitl.conn.recv_match(type=["COMMAND_ACK", "STATUSTEXT"], blocking=True, timeout=0.1)
        if m is not None and m.get_type() == "STATUSTEXT":
            texts.append(m.text)
        elif m is not None and m.command == mavutil.mavlink.MAV_CMD_DO_SET_MODE:
            hold = m
    assert hold is not None and hold.result == mavutil.mavlink.MAV_RESULT_DENIED
    assert any("Mode refused" in t and "sub 3" in t for t in texts), texts
    ok = sitl.command(mavutil.mavlink.MAV_CMD_DO_SET_MODE, custom, 3, 0)
    assert ok is not None and ok.result == ACCEPTED
    hb = sitl.recv("HEARTBEAT", condition=lambda m: m.custom_mode == 3)
    assert hb is not None and not hb.base_mode & ARMED
