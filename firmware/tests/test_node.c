/* The node end to end: MAVLink frames in, ESC pulses and MAVLink frames out (telemetry, arming,
 * manual control, failsafe, kill). Frames are built and decoded with the generated helpers. */
#include "qz_node_test.h"

static Bench b;

/* The ESC pulse (us) of motor i at throttle t, from Table 2's limits at 50 Hz (20 ms period). */
static double pulse_us(int i, double t)
{
    const double min[4] = {5.4, 5.4, 5.5, 6.0};
    return (min[i] + t * (7.6 - min[i])) * 200.0;
}


static void heartbeat_at_1_hz_says_type_autopilot_and_armed_bit(void)
{
    bench_init(&b);
    int beats = 0;
    mavlink_heartbeat_t hb = {0};
    for (int k = 0; k < 25; k++) { /* 0 .. 2.4 s */
        bench_tick(&b);
        const mavlink_message_t *m = bench_find(&b, MAVLINK_MSG_ID_HEARTBEAT, 0);
        if (m != NULL) {
            beats++;
            mavlink_msg_heartbeat_decode(m, &hb);
            QZ_CHECK(m->sysid == NODE_SYSID && m->compid == MAV_COMP_ID_AUTOPILOT1);
        }
    }
    QZ_CHECK(beats == 3);
    QZ_CHECK(hb.type == MAV_TYPE_QUADROTOR && hb.autopilot == MAV_AUTOPILOT_GENERIC);
    QZ_CHECK((hb.base_mode & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED) && !(hb.base_mode & MAV_MODE_FLAG_SAFETY_ARMED));
    QZ_CHECK(hb.system_status == MAV_STATE_STANDBY);
    QZ_CHECK(b.bad_frames == 0);
    bench_arm(&b);
    for (int k = 0; k < 11 && bench_find(&b, MAVLINK_MSG_ID_HEARTBEAT, 0) == NULL; k++) {
        bench_run_linked(&b, 1);
    }
    mavlink_msg_heartbeat_decode(bench_find(&b, MAVLINK_MSG_ID_HEARTBEAT, 0), &hb);
    QZ_CHECK((hb.base_mode & MAV_MODE_FLAG_SAFETY_ARMED) && hb.system_status == MAV_STATE_ACTIVE);
}

/* Stream counts over 2 s of ticks at the given period, from 50 ms on (the streams start 1 ms
 * apart, so at 0 only the first is due). */
static void count_streams(uint64_t dt_us, int *attitude, int *sys_status, int *servo)
{
    bench_init(&b);
    b.dt_us = dt_us;
    *attitude = *sys_status = *servo = 0;
    while (b.t_us < 50000u) {
        bench_tick(&b);
    }
    while (b.t_us < 2050000u) {
        bench_tick(&b);
        *attitude += bench_count(&b, MAVLINK_MSG_ID_ATTITUDE);
        *sys_status += bench_count(&b, MAVLINK_MSG_ID_SYS_STATUS);
        *servo += bench_count(&b, MAVLINK_MSG_ID_SERVO_OUTPUT_RAW);
    }
}

static void telemetry_rates_follow_tick_time_not_tick_count(void)
{
    int a10, s10, v10, a50, s50, v50;
    count_streams(100000u, &a10, &s10, &v10); /* 10 Hz ticks */
    count_streams(20000u, &a50, &s50, &v50);  /* 50 Hz ticks */
    /* SR_ATTITUDE 10 Hz, SR_SYS_STATUS 1 Hz, SR_SERVO_OUT 5 Hz over 2 s, whatever the tick rate. */
    QZ_CHECK(a10 == 20 && a50 == 20);
    QZ_CHECK(s10 == 2 && s50 == 2);
    QZ_CHECK(v10 == 10 && v50 == 10);
}

static void attitude_and_imu_telemetry_describe_a_level_vehicle(void)
{
    bench_init(&b);
    b.no_dither = true; /* the zero-rate counts exactly (two ticks are not a stuck gyro) */
    bench_tick(&b);
    bench_tick(&b); /* the streams start 1 ms apart: all are due by the second 10 Hz tick */
    mavlink_attitude_t att;
    mavlink_scaled_imu_t imu;
    mavlink_raw_imu_t raw;
    mavlink_battery_status_t bat;
    mavlink_msg_attitude_decode(bench_find(&b, MAVLINK_MSG_ID_ATTITUDE, 0), &att);
    mavlink_msg_scaled_imu_decode(bench_find(&b, MAVLINK_MSG_ID_SCALED_IMU, 0), &imu);
    mavlink_msg_raw_imu_decode(bench_find(&b, MAVLINK_MSG_ID_RAW_IMU, 0), &raw);
    mavlink_msg_battery_status_decode(bench_find(&b, MAVLINK_MSG_ID_BATTERY_STATUS, 0), &bat);
    QZ_CHECK_NEAR(att.roll, 0.0, 0.02);
    QZ_CHECK_NEAR(att.pitch, 0.0, 0.02);
    QZ_CHECK_NEAR(imu.zacc, -1000.0, 15.0); /* specific force at rest, FRD: up is -z */
    QZ_CHECK(raw.xgyro == (int16_t)bench_gyro_counts(0.0f) && raw.zacc == (int16_t)bench_acc_counts(-9.80665f));
    QZ_CHECK(bat.voltages[0] == 11100 && bat.voltages[1] == UINT16_MAX && bat.current_battery == 250);
}

static void arming_needs_the_link_and_low_throttle_and_says_why(void)
{
    bench_init(&b);
    gcs_command(&b, MAV_CMD_COMPONENT_ARM_DISARM, 1, 0, 0, 0, 0, 0, 0);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_COMPONENT_ARM_DISARM) == MAV_RESULT_DENIED);
    QZ_CHECK(bench_said(&b, "no GCS heartbeat"));
    QZ_CHECK(!b.out.vehicle.armed);

    gcs_heartbeat(&b);
    gcs_manual(&b, 400);
    gcs_command(&b, MAV_CMD_COMPONENT_ARM_DISARM, 1, 0, 0, 0, 0, 0, 0);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_COMPONENT_ARM_DISARM) == MAV_RESULT_DENIED);
    QZ_CHECK(bench_said(&b, "Arm refused: throttle not low"));
    QZ_CHECK(!b.out.vehicle.armed);

    bench_arm(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_COMPONENT_ARM_DISARM) == MAV_RESULT_ACCEPTED);
    QZ_CHECK(b.out.vehicle.armed && bench_said(&b, "Armed"));

    gcs_heartbeat(&b);
    gcs_command(&b, MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 0, 0, 0, 0, 0);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_COMPONENT_ARM_DISARM) == MAV_RESULT_ACCEPTED);
    QZ_CHECK(!b.out.vehicle.armed && bench_said(&b, "Disarmed"));
}

static void manual_control_throttle_drives_every_esc(void)
{
    bench_init(&b);
    bench_arm(&b);
    gcs_heartbeat(&b);
    gcs_manual(&b, 500); /* the paper's speed command: half */
    bench_tick(&b);
    for (int i = 0; i < 4; i++) {
        QZ_CHECK_NEAR(b.out.vehicle.esc.pulse_us[i], pulse_us(i, 0.5), 0.01);
    }
    /* SERVO_OUTPUT_RAW reports the same pulses (5 Hz: within the next ticks). */
    mavlink_servo_output_raw_t s = {0};
    for (int k = 0; k < 3 && s.servo1_raw == 0; k++) {
        const mavlink_message_t *m = bench_find(&b, MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, 0);
        if (m != NULL) {
            mavlink_msg_servo_output_raw_decode(m, &s);
        } else {
            gcs_heartbeat(&b);
            bench_tick(&b);
        }
    }
    QZ_CHECK(s.servo1_raw == 1300 && s.servo4_raw == 1360 && s.servo5_raw == 0);
    gcs_manual(&b, 1000);
    bench_tick(&b);
    QZ_CHECK_NEAR(b.out.vehicle.esc.pulse_us[3], 1520.0, 0.01); /* full: 7.6 % */
    gcs_manual(&b, -300); /* negative thrust is no thrust */
    bench_tick(&b);
    QZ_CHECK_NEAR(b.out.vehicle.esc.pulse_us[3], 1200.0, 0.01);
}

/* The pilot's command stream (MANUAL_CONTROL), flowing while armed, stops: the paper's fast stop,
 * FS_CMD_TIMEOUT (0.5 s), in the first tick past it, while the ground station is still there. */
static void command_stream_loss_disarms_after_its_timeout_the_same_tick(void)
{
    bench_init(&b);
    bench_arm(&b);
    gcs_heartbeat(&b);
    gcs_manual(&b, 500);
    bench_tick(&b);
    uint64_t last = b.t_us - b.dt_us;
    while (b.t_us - last <= 500000u) {
        gcs_heartbeat(&b); /* the ground station keeps its heartbeat: only the stream stops */
        bench_tick(&b);    /* up to 0.5 s without MANUAL_CONTROL: still armed */
        QZ_CHECK(b.out.vehicle.armed && !b.out.failsafe);
    }
    gcs_heartbeat(&b);
    bench_tick(&b); /* 0.6 s */
    QZ_CHECK(b.out.failsafe && !b.out.vehicle.armed && b.out.link_ok);
    QZ_CHECK(b.out.vehicle.decision.supervisor.failsafe == QZ_FS_COMMAND);
    for (int i = 0; i < 4; i++) {
        QZ_CHECK_NEAR(b.out.vehicle.esc.pulse_us[i], 1000.0, 1e-3);
    }
    QZ_CHECK(bench_said(&b, "Failsafe: pilot commands lost"));
    gcs_heartbeat(&b);
    bench_tick(&b);
    QZ_CHECK(!b.out.failsafe); /* once per loss */
}

/* Armed from a ground station that sends no MANUAL_CONTROL (MAVSDK, MAVProxy and QGroundControl at
 * their defaults): its 1 Hz heartbeat alone keeps the vehicle armed, and when it stops the vehicle
 * disarms in the first tick past FS_LINK_TIMEOUT (3 s). This is what used to disarm a vehicle armed
 * from MAVProxy 0.36-0.5 s after the arm. */
static void a_1_hz_heartbeat_alone_keeps_it_armed_and_its_loss_disarms_after_the_timeout(void)
{
    bench_init(&b);
    bench_settle(&b);
    gcs_heartbeat(&b);
    gcs_command(&b, MAV_CMD_COMPONENT_ARM_DISARM, 1, 0, 0, 0, 0, 0, 0);
    bench_tick(&b);
    QZ_CHECK(b.out.vehicle.armed);
    for (int k = 0; k < 50; k++) { /* 5 s of a 1 Hz heartbeat at the 10 Hz loop */
        if (k % 10 == 9) {
            gcs_heartbeat(&b);
        }
        bench_tick(&b);
        QZ_CHECK(b.out.vehicle.armed && !b.out.failsafe);
    }
    uint64_t last = b.t_us - b.dt_us; /* the last heartbeat came with the last tick of the loop */
    while (b.t_us - last <= 3000000u) {
        bench_tick(&b);
        QZ_CHECK(b.out.vehicle.armed);
    }
    bench_tick(&b);
    QZ_CHECK(b.out.failsafe && !b.out.vehicle.armed && !b.out.link_ok);
    QZ_CHECK(bench_said(&b, "Failsafe: no ground link"));
}

static void hold_throttle_action_keeps_the_motors_on_link_loss(void)
{
    bench_init(&b);
    gcs_heartbeat(&b);
    gcs_param_set(&b, "FS_LINK_ACTION", 1.0f);
    gcs_param_set(&b, "FS_CMD_ACTION", 1.0f);
    bench_tick(&b);
    bench_arm(&b);
    gcs_manual(&b, 500);
    bench_tick(&b);
    for (int k = 0; k < 40; k++) { /* 4 s: past both timeouts */
        bench_tick(&b);
    }
    QZ_CHECK(b.out.vehicle.armed && !b.out.link_ok);
    QZ_CHECK_NEAR(b.out.vehicle.esc.pulse_us[0], pulse_us(0, 0.5), 0.01);
}

static void kill_stops_the_motors_the_same_tick(void)
{
    /* Forced disarm (21196) and flight termination both kill. */
    for (int way = 0; way < 2; way++) {
        bench_init(&b);
        bench_arm(&b);
        gcs_heartbeat(&b);
        gcs_manual(&b, 800);
        bench_tick(&b);
        QZ_CHECK(b.out.vehicle.esc.pulse_us[0] > 1400.0f);
        if (way == 0) {
            gcs_command(&b, MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196, 0, 0, 0, 0, 0);
        } else {
            gcs_command(&b, MAV_CMD_DO_FLIGHTTERMINATION, 1, 0, 0, 0, 0, 0, 0);
        }
        bench_tick(&b);
        QZ_CHECK(!b.out.vehicle.armed && bench_said(&b, "Kill"));
        QZ_CHECK_NEAR(b.out.vehicle.esc.pulse_us[0], 1000.0, 1e-3);
        QZ_CHECK(bench_ack(&b, way == 0 ? MAV_CMD_COMPONENT_ARM_DISARM : MAV_CMD_DO_FLIGHTTERMINATION) ==
                 MAV_RESULT_ACCEPTED);
        /* Re-arming needs the throttle low again: the kill zeroed it, the ground's 800 is gone. */
        QZ_CHECK_NEAR(b.node.throttle, 0.0, 0.0);
    }
}

/* SYS_STATUS's PREARM_CHECK is healthy exactly when an arm would be granted now (MAVSDK's
 * is_armable, QGroundControl's ready indicator), and a STATUSTEXT names the check that blocks it
 * whenever that changes. Both stayed silent before: MAVSDK's is_armable was always false. */
static bool prearm_healthy(const Bench *bench, bool *seen)
{
    const mavlink_message_t *m = bench_find(bench, MAVLINK_MSG_ID_SYS_STATUS, 0);
    if (m == NULL) {
        return false;
    }
    mavlink_sys_status_t st;
    mavlink_msg_sys_status_decode(m, &st);
    *seen = true;
    QZ_CHECK((st.onboard_control_sensors_present & MAV_SYS_STATUS_PREARM_CHECK) != 0u);
    return (st.onboard_control_sensors_health & MAV_SYS_STATUS_PREARM_CHECK) != 0u;
}

static void the_prearm_bit_and_text_say_whether_an_arm_would_be_granted(void)
{
    bench_init(&b);
    bool seen = false, healthy = prearm_healthy(&b, &seen);
    int named = 0;
    for (int k = 0; k < 20; k++) { /* 2 s, no ground station: the link check blocks it */
        bench_tick(&b);
        healthy = prearm_healthy(&b, &seen) || healthy;
        named += bench_said(&b, "Prearm: no GCS heartbeat");
    }
    QZ_CHECK(seen && !healthy && named == 1);
    bench_settle(&b); /* linked, converged, the bias found at rest */
    gcs_heartbeat(&b);
    bench_tick(&b);
    healthy = false;
    for (int k = 0; k < 12 && !healthy; k++) {
        gcs_heartbeat(&b);
        bench_tick(&b);
        healthy = prearm_healthy(&b, &seen);
    }
    QZ_CHECK(healthy);
    gcs_heartbeat(&b);
    gcs_manual(&b, 0);
    gcs_command(&b, MAV_CMD_COMPONENT_ARM_DISARM, 1, 0, 0, 0, 0, 0, 0);
    bench_tick(&b);
    QZ_CHECK(b.out.vehicle.armed); /* healthy meant it: the arm is granted */
    /* Disarmed again, a throttle flickering across the arming limit every tick is said at most
     * once a second (3 s at 10 Hz: at most 3 texts, not 30). */
    gcs_heartbeat(&b);
    gcs_command(&b, MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 0, 0, 0, 0, 0);
    bench_tick(&b);
    int flicker = 0;
    for (int k = 0; k < 30; k++) {
        gcs_heartbeat(&b);
        gcs_manual(&b, k % 2 ? 500 : 0);
        bench_tick(&b);
        flicker += bench_count_said(&b, "Prearm");
    }
    QZ_CHECK(flicker >= 2 && flicker <= 4);
}

int main(void)
{
    QZ_RUN(the_prearm_bit_and_text_say_whether_an_arm_would_be_granted);
    QZ_RUN(heartbeat_at_1_hz_says_type_autopilot_and_armed_bit);
    QZ_RUN(telemetry_rates_follow_tick_time_not_tick_count);
    QZ_RUN(attitude_and_imu_telemetry_describe_a_level_vehicle);
    QZ_RUN(arming_needs_the_link_and_low_throttle_and_says_why);
    QZ_RUN(manual_control_throttle_drives_every_esc);
    QZ_RUN(command_stream_loss_disarms_after_its_timeout_the_same_tick);
    QZ_RUN(a_1_hz_heartbeat_alone_keeps_it_armed_and_its_loss_disarms_after_the_timeout);
    QZ_RUN(hold_throttle_action_keeps_the_motors_on_link_loss);
    QZ_RUN(kill_stops_the_motors_the_same_tick);
    QZ_TEST_EXIT();
}
