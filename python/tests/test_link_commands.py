"""Commands with COMMAND_ACK, MANUAL_CONTROL, and the telemetry-capacity estimate."""

import pytest
from fake_vehicle import KILL, VehicleLink, eventually, ml

from quetzal.link import CommandFailed, LinkError, LinkTimeout, commands
from quetzal.link.capacity import capacity_warning, telemetry_load, wire_bytes


def ready(**kw):
    pair = VehicleLink(**kw)
    vehicle, link = pair.__enter__()
    link.wait_heartbeat(3.0)
    return pair, vehicle, link


@pytest.fixture
def pair():
    p, vehicle, link = ready()
    yield vehicle, link
    p.__exit__(None, None, None)


def test_arm_then_disarm_are_acknowledged(pair):
    vehicle, link = pair
    ack = commands.arm(link)
    assert (ack.command, ack.result_name, ack.tries) == ("MAV_CMD_COMPONENT_ARM_DISARM", "MAV_RESULT_ACCEPTED", 1)
    assert vehicle.armed
    commands.disarm(link)
    assert not vehicle.armed
    sent = vehicle.commands[-1]
    assert (sent.command, sent.param1, sent.target_system) == (ml.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1)


def test_kill_carries_the_force_code(pair):
    vehicle, link = pair
    commands.arm(link)
    commands.kill(link)
    assert vehicle.killed and not vehicle.armed
    assert vehicle.commands[-1].param2 == KILL


def test_motor_test_sends_throttle_percent_and_time(pair):
    vehicle, link = pair
    commands.motor_test(link, 3, 20.0, 1.5)
    m = vehicle.commands[-1]
    assert (m.command, m.param1, m.param2, m.param3, m.param4) == (
        ml.MAV_CMD_DO_MOTOR_TEST, 3, ml.MOTOR_TEST_THROTTLE_PERCENT, 20.0, 1.5)
    assert vehicle.motor_test == (3, 20.0, 1.5)


def test_a_denied_command_reports_the_result_name(pair):
    vehicle, link = pair
    commands.arm(link)
    with pytest.raises(CommandFailed) as err:
        commands.motor_test(link, 1, 10.0, 1.0)
    assert err.value.result_name == "MAV_RESULT_DENIED"
    # The vehicle's STATUSTEXT sent with the refusal says why.
    assert str(err.value) == ("MAV_CMD_DO_MOTOR_TEST: the vehicle answered MAV_RESULT_DENIED "
                              "(Motor test refused: armed)")


def test_an_unsupported_command_is_reported(pair):
    vehicle, link = pair
    with pytest.raises(CommandFailed, match="MAV_RESULT_UNSUPPORTED"):
        commands.command_long(link, ml.MAV_CMD_DO_SET_MODE, (1,))


def test_a_lost_command_is_resent_with_the_confirmation_counted_up():
    p, vehicle, link = ready(ignore_commands=2)
    try:
        ack = commands.arm(link, timeout=0.2, tries=3)
        assert ack.tries == 3
        assert [c.confirmation for c in vehicle.commands] == [0, 1, 2]
    finally:
        p.__exit__(None, None, None)


def test_no_ack_at_all_is_a_timeout():
    p, vehicle, link = ready(ignore_commands=5)
    try:
        with pytest.raises(LinkTimeout, match="no COMMAND_ACK after 2 tries"):
            commands.arm(link, timeout=0.1, tries=2)
    finally:
        p.__exit__(None, None, None)


@pytest.mark.parametrize("duty, pct", [(5.0, 0.0), (7.5, 50.0), (10.0, 100.0), (6.0, 20.0)])
def test_duty_maps_linearly_over_the_nominal_esc_range(duty, pct):
    assert commands.duty_to_throttle_pct(duty) == pytest.approx(pct)


@pytest.mark.parametrize("duty", [4.9, 10.1])
def test_duty_outside_the_esc_range_is_refused(duty):
    with pytest.raises(LinkError, match=r"\[5, 10\]"):
        commands.duty_to_throttle_pct(duty)


def test_manual_control_throttle_steps_reach_the_vehicle(pair):
    vehicle, link = pair
    throttle = commands.Throttle(step=0.1)
    for _ in range(3):
        commands.manual_control(link, throttle.up())
    assert eventually(lambda: len(vehicle.manual) == 3)
    assert [m.z for m in vehicle.manual] == [100, 200, 300]
    assert all((m.x, m.y, m.r, m.target) == (0, 0, 0, 1) for m in vehicle.manual)
    commands.manual_control(link, throttle.zero())
    assert eventually(lambda: vehicle.throttle == 0.0)


def test_throttle_stays_within_zero_and_one():
    t = commands.Throttle(step=0.3)
    assert [t.up() for _ in range(5)][-1] == 1.0
    assert [t.down() for _ in range(5)][-1] == 0.0


def test_wire_bytes_follow_the_message_definitions():
    # common.xml: ATTITUDE = uint32 time_boot_ms + 6 floats = 28 payload bytes; SERVO_OUTPUT_RAW =
    # uint32 + uint8 port + 8 uint16 servos + 8 uint16 extension servos = 37; MAVLink 2 adds 10 + 2.
    assert wire_bytes("ATTITUDE") == 40
    assert wire_bytes("SERVO_OUTPUT_RAW") == 49
    assert wire_bytes("ATTITUDE", signed=True) == 53


def test_capacity_warns_only_past_the_links_bytes_per_second():
    rates = {"ATTITUDE": 50, "SERVO_OUTPUT_RAW": 50}
    load = telemetry_load(rates, 57600)
    assert load.bytes_per_s == 50 * 40 + 50 * 49
    assert load.capacity_bytes_per_s == 5760
    assert capacity_warning(load, 57600) is None
    slow = telemetry_load(rates, 9600)
    warning = capacity_warning(slow, 9600)
    assert "4450 B/s" in warning and "960 B/s" in warning and "SERVO_OUTPUT_RAW" in warning


def test_capacity_rejects_unknown_messages():
    with pytest.raises(LinkError, match="not a MAVLink message"):
        telemetry_load({"NOT_A_MESSAGE": 1}, 57600)


def test_capacity_note_reports_the_load_or_the_warning():
    from quetzal.link.capacity import capacity_note

    assert capacity_note({"ATTITUDE": 10}, 57600) == "telemetry: 400 of 5760 B/s at 57600 baud"
    assert capacity_note({"ATTITUDE": 10}, 57600, quiet=True) is None
    assert capacity_note({"ATTITUDE": 100}, 9600).startswith("warning: telemetry needs 4000 B/s")
