/* COMMAND_LONG through the node: motor test, gyro calibration, message requests, the rest. */
#include "qz_node_test.h"

static Bench b;

static void motor_test_drives_one_motor_capped_and_timed(void)
{
    bench_init(&b);
    gcs_heartbeat(&b);
    /* Motor 2 at 50 % for 10 s: capped to MOT_TEST_MAX_THR 20 % and MOT_TEST_MAX_S 5 s. */
    gcs_command(&b, MAV_CMD_DO_MOTOR_TEST, 2, MOTOR_TEST_THROTTLE_PERCENT, 50, 10, 0, 0, 0);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_DO_MOTOR_TEST) == MAV_RESULT_ACCEPTED);
    QZ_CHECK(bench_said(&b, "capped"));
    QZ_CHECK(!b.out.vehicle.armed && b.out.custom_mode == QZ_MODE_MOTOR_TEST);
    QZ_CHECK_NEAR(b.out.vehicle.esc.pulse_us[1], (5.4 + 0.2 * (7.6 - 5.4)) * 200.0, 0.01);
    QZ_CHECK_NEAR(b.out.vehicle.esc.pulse_us[0], 1000.0, 1e-3);
    QZ_CHECK_NEAR(b.out.vehicle.esc.pulse_us[2], 1000.0, 1e-3);
    QZ_CHECK_NEAR(b.out.vehicle.esc.pulse_us[3], 1000.0, 1e-3);
    int on = 1;
    for (int k = 0; k < 60; k++) {
        bench_run_linked(&b, 1);
        on += b.out.vehicle.esc.pulse_us[1] > 1001.0f;
    }
    QZ_CHECK(on == 50); /* 5 s at 10 Hz */
    QZ_CHECK(b.out.custom_mode == QZ_MODE_OPEN_LOOP);
}

static void motor_test_is_refused_when_armed_or_malformed(void)
{
    bench_init(&b);
    gcs_heartbeat(&b);
    gcs_command(&b, MAV_CMD_DO_MOTOR_TEST, 5, MOTOR_TEST_THROTTLE_PERCENT, 10, 1, 0, 0, 0);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_DO_MOTOR_TEST) == MAV_RESULT_DENIED);
    gcs_command(&b, MAV_CMD_DO_MOTOR_TEST, 1, MOTOR_TEST_THROTTLE_PWM, 1500, 1, 0, 0, 0);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_DO_MOTOR_TEST) == MAV_RESULT_DENIED);
    bench_arm(&b);
    QZ_CHECK(b.out.vehicle.armed);
    gcs_heartbeat(&b);
    gcs_command(&b, MAV_CMD_DO_MOTOR_TEST, 1, MOTOR_TEST_THROTTLE_PERCENT, 10, 1, 0, 0, 0);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_DO_MOTOR_TEST) == MAV_RESULT_TEMPORARILY_REJECTED);
}

/* The default gyro's reading (deg/s) for a count, by its voltage chain. */
static double reading_dps(uint16_t c) { return ((double)c * 3.3 / 1023.0 - 1.35) / 0.002; }

static void gyro_calibration_at_rest_makes_the_rest_rate_zero(void)
{
    bench_init(&b);
    b.no_dither = true; /* the average is checked to a thousandth of a count */
    b.gyro_counts[0] = bench_gyro_counts(3.0f); /* a biased x gyro */
    b.gyro_counts[2] = bench_gyro_counts(-2.0f);
    gcs_heartbeat(&b);
    gcs_command(&b, MAV_CMD_PREFLIGHT_CALIBRATION, 1, 0, 0, 0, 0, 0, 0);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_PREFLIGHT_CALIBRATION) == MAV_RESULT_IN_PROGRESS);
    QZ_CHECK(b.out.custom_mode == QZ_MODE_CALIBRATING);
    int result = -1;
    for (int k = 0; k < 40 && result < 0; k++) {
        bench_run_linked(&b, 1);
        result = bench_ack(&b, MAV_CMD_PREFLIGHT_CALIBRATION);
    }
    QZ_CHECK(result == MAV_RESULT_ACCEPTED);
    QZ_CHECK(bench_said(&b, "Gyro calibration done"));
    QZ_CHECK(b.out.params_changed);
    QZ_CHECK_NEAR(b.node.params.value[qz_params_find("CAL_GYRO_B0")], reading_dps(b.gyro_counts[0]), 1e-3);
    QZ_CHECK_NEAR(b.node.params.value[qz_params_find("CAL_GYRO_B2")], reading_dps(b.gyro_counts[2]), 1e-3);
    bench_run_linked(&b, 1);
    QZ_CHECK_NEAR(b.out.vehicle.imu.gyro.rate.x, 0.0, 1e-5);
    QZ_CHECK_NEAR(b.out.vehicle.imu.gyro.rate.z, 0.0, 1e-5);
}

static void gyro_calibration_retries_while_moving_then_fails(void)
{
    bench_init(&b);
    gcs_heartbeat(&b);
    gcs_command(&b, MAV_CMD_PREFLIGHT_CALIBRATION, 1, 0, 0, 0, 0, 0, 0);
    bench_tick(&b);
    int result = -1, retries = 0;
    for (int k = 0; k < 100 && result < 0; k++) {
        b.gyro_counts[1] = bench_gyro_counts(k % 2 ? 30.0f : -30.0f); /* shaken */
        bench_run_linked(&b, 1);
        result = bench_ack(&b, MAV_CMD_PREFLIGHT_CALIBRATION);
        retries += bench_said(&b, "moving, try");
    }
    QZ_CHECK(result == MAV_RESULT_FAILED && retries == 2);
    QZ_CHECK(bench_said(&b, "failed"));
    QZ_CHECK_NEAR(b.node.params.value[qz_params_find("CAL_GYRO_B1")], 0.0, 0.0);
}

static void requested_messages_are_acked_then_sent(void)
{
    bench_init(&b);
    gcs_heartbeat(&b);
    gcs_command(&b, MAV_CMD_REQUEST_MESSAGE, MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0);
    gcs_command(&b, MAV_CMD_REQUEST_MESSAGE, 9999, 0, 0, 0, 0, 0, 0);
    bench_tick(&b);
    const mavlink_message_t *m = bench_find(&b, MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0);
    QZ_CHECK(m != NULL);
    if (m != NULL) {
        mavlink_autopilot_version_t v;
        mavlink_msg_autopilot_version_decode(m, &v);
        QZ_CHECK(v.capabilities & MAV_PROTOCOL_CAPABILITY_MAVLINK2);
        QZ_CHECK(v.capabilities & MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST);
    }
    /* Two ACKs: ACCEPTED for AUTOPILOT_VERSION, then DENIED for an id the node cannot send. */
    QZ_CHECK(bench_ack(&b, MAV_CMD_REQUEST_MESSAGE) == MAV_RESULT_DENIED);
    bench_run_linked(&b, 3); /* not every stream is due now; ask for one that is not */
    gcs_command(&b, MAV_CMD_REQUEST_MESSAGE, MAVLINK_MSG_ID_BATTERY_STATUS, 0, 0, 0, 0, 0, 0);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_REQUEST_MESSAGE) == MAV_RESULT_ACCEPTED);
    QZ_CHECK(bench_count(&b, MAVLINK_MSG_ID_BATTERY_STATUS) == 1);
}

static void unknown_commands_are_unsupported_and_acks_go_to_the_sender(void)
{
    bench_init(&b);
    gcs_command(&b, MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10);
    gcs_command(&b, MAV_CMD_PREFLIGHT_CALIBRATION, 0, 0, 0, 0, 1, 0, 0); /* accelerometer */
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_NAV_TAKEOFF) == MAV_RESULT_UNSUPPORTED);
    QZ_CHECK(bench_ack(&b, MAV_CMD_PREFLIGHT_CALIBRATION) == MAV_RESULT_UNSUPPORTED);
    mavlink_command_ack_t ack;
    mavlink_msg_command_ack_decode(bench_find(&b, MAVLINK_MSG_ID_COMMAND_ACK, 0), &ack);
    QZ_CHECK(ack.target_system == GCS_SYSID && ack.target_component == GCS_COMPID);
    /* A command for another system is not ours to answer. */
    mavlink_message_t m;
    mavlink_msg_command_long_pack_status(GCS_SYSID, GCS_COMPID, &b.gcs_tx, &m, 42, 1, MAV_CMD_NAV_TAKEOFF, 0,
                                         0, 0, 0, 0, 0, 0, 0);
    bench_send(&b, &m);
    bench_tick(&b);
    QZ_CHECK(bench_count(&b, MAVLINK_MSG_ID_COMMAND_ACK) == 0);
}

static void missions_are_empty_and_ftp_is_refused_at_once(void)
{
    bench_init(&b);
    mavlink_message_t m;
    mavlink_msg_mission_request_list_pack_status(GCS_SYSID, GCS_COMPID, &b.gcs_tx, &m, NODE_SYSID, 1,
                                                 MAV_MISSION_TYPE_MISSION);
    bench_send(&b, &m);
    uint8_t payload[251] = {0};
    payload[0] = 7; /* seq 7 */
    payload[3] = MAV_FTP_OPCODE_OPENFILERO;
    mavlink_msg_file_transfer_protocol_pack_status(GCS_SYSID, GCS_COMPID, &b.gcs_tx, &m, 0, NODE_SYSID, 1, payload);
    bench_send(&b, &m);
    bench_tick(&b);
    mavlink_mission_count_t mc;
    mavlink_msg_mission_count_decode(bench_find(&b, MAVLINK_MSG_ID_MISSION_COUNT, 0), &mc);
    QZ_CHECK(mc.count == 0 && mc.target_system == GCS_SYSID);
    mavlink_file_transfer_protocol_t ftp;
    mavlink_msg_file_transfer_protocol_decode(bench_find(&b, MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL, 0), &ftp);
    QZ_CHECK(ftp.payload[3] == MAV_FTP_OPCODE_NAK && ftp.payload[5] == MAV_FTP_OPCODE_OPENFILERO);
    QZ_CHECK(ftp.payload[0] == 8 && ftp.payload[4] == 1 && ftp.payload[12] == MAV_FTP_ERR_FILENOTFOUND);
    QZ_CHECK(ftp.target_system == GCS_SYSID);
}

static void message_interval_sets_the_stream_rate(void)
{
    bench_init(&b);
    gcs_command(&b, MAV_CMD_SET_MESSAGE_INTERVAL, MAVLINK_MSG_ID_ATTITUDE, 500000, 0, 0, 0, 0, 0);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_SET_MESSAGE_INTERVAL) == MAV_RESULT_ACCEPTED);
    int n = 0;
    for (int k = 0; k < 20; k++) {
        bench_tick(&b);
        n += bench_count(&b, MAVLINK_MSG_ID_ATTITUDE);
    }
    QZ_CHECK(n == 4); /* 2 Hz over 2 s */
    gcs_command(&b, MAV_CMD_SET_MESSAGE_INTERVAL, MAVLINK_MSG_ID_HEARTBEAT, -1, 0, 0, 0, 0, 0);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_SET_MESSAGE_INTERVAL) == MAV_RESULT_DENIED); /* never silent */
}

/* A store that keeps what the node saves (the board's IMU_RATE 10 loaded, as bench_init's). */
static float saved[QZ_PARAMS_MAX];
static int saves;
static int keep_saved(void *ctx, const float *values, size_t n)
{
    (void)ctx;
    memcpy(saved, values, n * sizeof *values);
    saves++;
    return 0;
}

/* The accelerometer counts of a board at rest rolled 2 deg and pitched 1 deg on a level airframe. */
static void tilt_board(Bench *bb)
{
    const double g = 9.80665, phi = 2.0 * 3.14159265358979 / 180.0, theta = phi / 2.0;
    bb->acc_counts[0] = bench_acc_counts((float)(g * sin(theta)));
    bb->acc_counts[1] = bench_acc_counts((float)(-g * sin(phi) * cos(theta)));
    bb->acc_counts[2] = bench_acc_counts((float)(-g * cos(phi) * cos(theta)));
}

static void level_calibration_stores_the_board_tilt(void)
{
    const QzParamStore store = {NULL, bench_paper_rate_load, keep_saved, NULL, NULL};
    bench_init_store(&b, &store);
    saves = 0;
    /* Exact gyro counts: the bench's dither of one count every other tick swings the estimate by
     * 1.4e-3 rad per tick, which would blur the level check below by as much. */
    b.no_dither = true;
    tilt_board(&b);
    gcs_heartbeat(&b);
    gcs_command(&b, MAV_CMD_PREFLIGHT_CALIBRATION, 0, 0, 0, 0, 2, 0, 0);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_PREFLIGHT_CALIBRATION) == MAV_RESULT_TEMPORARILY_REJECTED);
    QZ_CHECK(bench_said(&b, "keep the vehicle still and level")); /* not converged yet */
    bench_run_linked(&b, 600); /* 60 s: the estimator and its rest bias settled (test_vehicle_level.c) */
    gcs_command(&b, MAV_CMD_PREFLIGHT_CALIBRATION, 0, 0, 0, 0, 2, 0, 0);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_PREFLIGHT_CALIBRATION) == MAV_RESULT_ACCEPTED);
    QZ_CHECK(bench_said(&b, "Level calibration done: roll 2."));
    const int roll = qz_params_find("CAL_LEVEL_ROLL"), pitch = qz_params_find("CAL_LEVEL_PITCH");
    /* The board's tilt within the accelerometer's quantisation (half a count is 0.31 deg here). */
    QZ_CHECK_NEAR((double)b.node.params.value[roll], 2.0 * 3.14159265358979 / 180.0, 0.0076);
    QZ_CHECK_NEAR((double)b.node.params.value[pitch], 3.14159265358979 / 180.0, 0.0095);
    QZ_CHECK(saves == 1 && saved[roll] == b.node.params.value[roll] && saved[pitch] == b.node.params.value[pitch]);
    QZ_CHECK(b.node.vehicle.settings.level_rad[0] == b.node.params.value[roll]);
    QZ_CHECK(b.node.vehicle.settings.level_rad[1] == b.node.params.value[pitch]);
    bench_run_linked(&b, 600); /* the vehicle restarted in the new frame: settled again, level */
    QzEuler e = qz_quat_to_euler(b.out.vehicle.estimate.q);
    QZ_CHECK_NEAR((double)e.phi, 0.0, 1e-3);
    QZ_CHECK_NEAR((double)e.theta, 0.0, 1e-3);
}

static void level_calibration_is_refused_armed_in_a_motor_test_or_mixed(void)
{
    bench_init(&b);
    bench_arm(&b);
    QZ_CHECK(b.out.vehicle.armed);
    gcs_heartbeat(&b);
    gcs_command(&b, MAV_CMD_PREFLIGHT_CALIBRATION, 0, 0, 0, 0, 2, 0, 0);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_PREFLIGHT_CALIBRATION) == MAV_RESULT_TEMPORARILY_REJECTED);
    QZ_CHECK(bench_said(&b, "Level calibration refused: armed"));
    bench_init(&b);
    bench_settle(&b);
    gcs_heartbeat(&b);
    gcs_command(&b, MAV_CMD_DO_MOTOR_TEST, 1, MOTOR_TEST_THROTTLE_PERCENT, 10, 2, 0, 0, 0);
    bench_tick(&b);
    gcs_heartbeat(&b);
    gcs_command(&b, MAV_CMD_PREFLIGHT_CALIBRATION, 0, 0, 0, 0, 2, 0, 0);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_PREFLIGHT_CALIBRATION) == MAV_RESULT_TEMPORARILY_REJECTED);
    QZ_CHECK(bench_said(&b, "motor test"));
    /* Gyro and level in one command, or another param5, is not a calibration the node runs. */
    const float mixed[2][2] = {{1.0f, 2.0f}, {0.0f, 3.0f}};
    for (int k = 0; k < 2; k++) {
        gcs_command(&b, MAV_CMD_PREFLIGHT_CALIBRATION, mixed[k][0], 0, 0, 0, mixed[k][1], 0, 0);
        bench_tick(&b);
        QZ_CHECK(bench_ack(&b, MAV_CMD_PREFLIGHT_CALIBRATION) == MAV_RESULT_UNSUPPORTED);
    }
    QZ_CHECK(b.node.params.value[qz_params_find("CAL_LEVEL_ROLL")] == 0.0f);
}

/* PX4's clients send DO_SET_MODE with PX4's main and sub-mode (MAVSDK's hold() is main 4, sub 3;
 * return_to_launch() main 4, sub 5), and main 4 is our RATE: they were ACCEPTED and flew acro. */
static void foreign_modes_are_refused_by_name_and_a_chosen_mode_shows_before_arming(void)
{
    bench_init(&b);
    const float custom = (float)MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
    const float refused[][3] = {{custom, 4, 3}, {custom, 4, 5}, {custom, 3, 1}, {custom, 7, 0}, {custom, 5, 0},
                                {0, 3, 0}};
    for (size_t i = 0; i < sizeof refused / sizeof refused[0]; i++) {
        gcs_heartbeat(&b);
        gcs_command(&b, MAV_CMD_DO_SET_MODE, refused[i][0], refused[i][1], refused[i][2], 0, 0, 0, 0);
        bench_tick(&b);
        QZ_CHECK(bench_ack(&b, MAV_CMD_DO_SET_MODE) == MAV_RESULT_DENIED);
        QZ_CHECK(bench_said(&b, "Mode refused"));
        QZ_CHECK(b.node.flight_mode == QZ_FLIGHT_OPEN_LOOP && b.out.custom_mode == QZ_MODE_OPEN_LOOP);
    }
    gcs_command(&b, MAV_CMD_DO_SET_MODE, custom, (float)QZ_FLIGHT_STABILIZED, 0, 0, 0, 0, 0);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_DO_SET_MODE) == MAV_RESULT_ACCEPTED);
    /* Disarmed, HEARTBEAT's custom_mode is the mode chosen (it used to stay 0 until armed). */
    QZ_CHECK(!b.out.vehicle.armed && b.out.custom_mode == QZ_FLIGHT_STABILIZED);
}

int main(void)
{
    QZ_RUN(foreign_modes_are_refused_by_name_and_a_chosen_mode_shows_before_arming);
    QZ_RUN(motor_test_drives_one_motor_capped_and_timed);
    QZ_RUN(motor_test_is_refused_when_armed_or_malformed);
    QZ_RUN(gyro_calibration_at_rest_makes_the_rest_rate_zero);
    QZ_RUN(gyro_calibration_retries_while_moving_then_fails);
    QZ_RUN(requested_messages_are_acked_then_sent);
    QZ_RUN(unknown_commands_are_unsupported_and_acks_go_to_the_sender);
    QZ_RUN(missions_are_empty_and_ftp_is_refused_at_once);
    QZ_RUN(message_interval_sets_the_stream_rate);
    QZ_RUN(level_calibration_stores_the_board_tilt);
    QZ_RUN(level_calibration_is_refused_armed_in_a_motor_test_or_mixed);
    QZ_TEST_EXIT();
}
