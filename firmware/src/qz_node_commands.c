/*
 * COMMAND_LONG / COMMAND_INT: every command addressed to us gets a COMMAND_ACK (see docs/link.md).
 * Arm/disarm and kill, the motor test, the gyro and board-level calibrations at rest, message
 * requests.
 */
#include "qz_node_commands.h"
#include "quetzal/qz_units.h"
#include "qz_node_calibration.h"
#include "qz_node_params.h"
#include "qz_node_telemetry.h"

#include <math.h>

static void say(QzNode *n, uint8_t severity, const char *text) { qz_link_text(qz_node_link(n), severity, text); }

static void ack(QzNode *n, const QzCommand *c, uint8_t result)
{
    qz_node_ack(n, c->command, result, 0u, c->source_system, c->source_component);
}

/* Stops the motors at once (disarm, no motor test, no calibration, throttle 0), saying why. */
static void kill_motors(QzNode *n, const char *why)
{
    n->arm_request = false;
    n->throttle = 0.0f;
    n->kill_request = true; /* the vehicle's supervisor stops every motor in the next tick */
    n->motor_test_request = false;
    if (n->calibrate_gyro_pending) {
        qz_node_calibration_finish(n, MAV_RESULT_FAILED);
    }
    say(n, MAV_SEVERITY_CRITICAL, why);
}

static void arm_disarm(QzNode *n, const QzCommand *c, uint64_t time_us)
{
    (void)time_us;
    bool force = c->param[1] == QZ_ARM_FORCE_MAGIC;
    if (!(c->param[0] > 0.5f)) {
        if (force) {
            kill_motors(n, "Kill: forced disarm");
        }
        n->arm_request = false;
        ack(n, c, MAV_RESULT_ACCEPTED);
        return;
    }
    if (n->calibrate_gyro_pending) { /* the node's own activity; the vehicle checks the rest */
        ack(n, c, MAV_RESULT_DENIED);
        say(n, MAV_SEVERITY_WARNING, "Arm refused: gyro calibration running");
        return;
    }
    if (n->vehicle.armed) {
        n->arm_request = true;
        ack(n, c, MAV_RESULT_ACCEPTED);
        return;
    }
    /* The supervisor's arming checks run in this tick's qz_step (force does not skip them on a
     * test stand); the ACK, and a refusal's reason, follow it (qz_node_after_step). */
    n->arm_request = true;
    n->arm_ack_pending = true;
    n->arm_ack_system = c->source_system;
    n->arm_ack_component = c->source_component;
}

/* DO_MOTOR_TEST: the request is checked here; the supervisor caps its throttle and duration, runs
 * it only while disarmed and ends it (qz_supervisor.c). Throttle 0 stops a running test. */
static void motor_test(QzNode *n, const QzCommand *c, uint64_t time_us)
{
    (void)time_us;
    const char *no = NULL;
    uint8_t result = MAV_RESULT_DENIED;
    float inst = c->param[0], pct = c->param[2], secs = c->param[3];
    if (n->vehicle.armed || n->arm_request || n->calibrate_gyro_pending) {
        no = "Motor test refused: armed or calibrating";
        result = MAV_RESULT_TEMPORARILY_REJECTED;
    } else if (!(inst >= 1.0f && inst <= (float)QZ_MOTOR_COUNT) || inst != floorf(inst)) {
        no = "Motor test: the motor must be 1-4";
    } else if (c->param[1] != (float)MOTOR_TEST_THROTTLE_PERCENT) {
        no = "Motor test: only MOTOR_TEST_THROTTLE_PERCENT";
    } else if (!(pct >= 0.0f && pct <= 100.0f) || !(secs >= 0.0f && secs <= 1e6f)) {
        no = "Motor test: throttle 0-100 %, timeout >= 0 s";
    } else if (c->param[4] > 1.0f) {
        no = "Motor test: one motor at a time";
    }
    if (no != NULL) {
        ack(n, c, result);
        say(n, MAV_SEVERITY_WARNING, no);
        return;
    }
    const QzSupervisorSettings *caps = &n->vehicle.settings.supervisor;
    float thr = fminf(pct * 0.01f, caps->motor_test_max_throttle);
    float dur = fminf(secs, caps->motor_test_max_s);
    ack(n, c, MAV_RESULT_ACCEPTED);
    n->motor_test_request = true;
    n->motor_test_motor = (int8_t)(inst - 1.0f);
    n->motor_test_throttle = pct * 0.01f;
    n->motor_test_s = secs;
    if (!(thr > 0.0f) || !(dur > 0.0f)) {
        n->motor_test_throttle = 0.0f;
        say(n, MAV_SEVERITY_INFO, "Motor test stopped");
        return;
    }
    QzText t;
    qz_text_init(&t);
    qz_text_str(&t, "Motor test: motor ");
    qz_text_int(&t, (int32_t)inst);
    qz_text_str(&t, " at ");
    qz_text_fixed(&t, thr * 100.0f, 1);
    qz_text_str(&t, " % for ");
    qz_text_fixed(&t, dur, 1);
    qz_text_str(&t, pct * 0.01f > thr || secs > dur ? " s (capped)" : " s");
    say(n, MAV_SEVERITY_INFO, t.s);
}

/* An angle in degrees with two decimals below 10 deg and one above, so the text fits 50 characters. */
static void text_deg(QzText *t, float rad)
{
    float deg = rad * QZ_DEG_PER_RAD;
    qz_text_fixed(t, deg, fabsf(deg) < 9.995f ? 2 : 1);
}

/* Board level ("level horizon"): one measurement of the settled estimate at rest, stored as
 * CAL_LEVEL_ROLL / CAL_LEVEL_PITCH through the parameter path (checked, applied, saved), which
 * re-initialises the vehicle, so the estimator settles again in the new frame. */
static void level(QzNode *n, const QzCommand *c)
{
    float off[2];
    const char *no = NULL;
    if (n->vehicle.armed || n->arm_request || n->vehicle.safety.supervisor.state == QZ_SUP_MOTOR_TEST) {
        no = "Level calibration refused: armed or motor test";
    } else if (n->calibrate_gyro_pending) {
        no = "Level calibration refused: gyro calibration on";
    } else if (qz_vehicle_level_offsets(&n->vehicle, off) != QZ_OK) {
        no = "Level cal: keep the vehicle still and level";
    }
    if (no != NULL) {
        ack(n, c, MAV_RESULT_TEMPORARILY_REJECTED);
        say(n, MAV_SEVERITY_WARNING, no);
        return;
    }
    const int roll = qz_params_find("CAL_LEVEL_ROLL"), pitch = qz_params_find("CAL_LEVEL_PITCH");
    const float old_roll = n->params.value[roll];
    QzText why;
    if (qz_node_param_change(n, (size_t)roll, off[0], false, &why) != QZ_OK ||
        qz_node_param_change(n, (size_t)pitch, off[1], true, &why) != QZ_OK) {
        (void)qz_node_param_change(n, (size_t)roll, old_roll, false, NULL); /* both or neither */
        ack(n, c, MAV_RESULT_FAILED);
        say(n, MAV_SEVERITY_WARNING, why.s);
        return;
    }
    ack(n, c, MAV_RESULT_ACCEPTED);
    QzText t;
    qz_text_init(&t);
    qz_text_str(&t, "Level calibration done: roll ");
    text_deg(&t, off[0]);
    qz_text_str(&t, " pitch ");
    text_deg(&t, off[1]);
    qz_text_str(&t, " deg");
    say(n, MAV_SEVERITY_INFO, t.s);
}

static void calibration(QzNode *n, const QzCommand *c, uint64_t time_us)
{
    bool others = false;
    for (int i = 1; i < 7; i++) {
        others = others || (i != 4 && c->param[i] != 0.0f);
    }
    if (!others && c->param[0] == 0.0f && c->param[4] == 2.0f) {
        level(n, c);
    } else if (others || c->param[4] != 0.0f) {
        ack(n, c, MAV_RESULT_UNSUPPORTED);
        say(n, MAV_SEVERITY_WARNING, "Calibration: only gyro (p1 = 1) or level (p5 = 2)");
    } else if (c->param[0] == 0.0f) { /* all zero: cancel */
        if (n->calibrate_gyro_pending) {
            qz_node_calibration_finish(n, MAV_RESULT_FAILED);
            say(n, MAV_SEVERITY_INFO, "Gyro calibration cancelled");
        }
        ack(n, c, MAV_RESULT_ACCEPTED);
    } else if (c->param[0] != 1.0f) {
        ack(n, c, MAV_RESULT_DENIED);
    } else if (n->vehicle.armed || n->arm_request || n->vehicle.safety.supervisor.state == QZ_SUP_MOTOR_TEST) {
        ack(n, c, MAV_RESULT_TEMPORARILY_REJECTED);
        say(n, MAV_SEVERITY_WARNING, "Gyro calibration refused: armed or motor test");
    } else if (n->calibrate_gyro_pending) {
        ack(n, c, MAV_RESULT_IN_PROGRESS);
    } else {
        n->calibrate_gyro_pending = true;
        n->gyro_cal.attempt = 0u;
        n->gyro_cal.requester_system = c->source_system;
        n->gyro_cal.requester_component = c->source_component;
        qz_node_calibration_window(&n->gyro_cal, time_us);
        ack(n, c, MAV_RESULT_IN_PROGRESS);
        say(n, MAV_SEVERITY_INFO, "Gyro calibration: keep the vehicle still");
    }
}

static void request_message(QzNode *n, const QzCommand *c, float id)
{
    uint32_t msgid = id >= 0.0f && id < 16777216.0f ? (uint32_t)id : UINT32_MAX;
    if (!qz_node_can_send(msgid)) {
        ack(n, c, MAV_RESULT_DENIED);
        return;
    }
    ack(n, c, MAV_RESULT_ACCEPTED);
    QzReply r = {QZ_REPLY_MESSAGE, c->source_system, c->source_component, 0u, 0u, 0u, (uint16_t)msgid, 0, 0};
    qz_link_reply(qz_node_link(n), &r);
}

static const uint32_t kStreamMsg[QZ_STREAM_COUNT] = {
    MAVLINK_MSG_ID_HEARTBEAT, MAVLINK_MSG_ID_SYS_STATUS, MAVLINK_MSG_ID_ATTITUDE,
    MAVLINK_MSG_ID_ATTITUDE_QUATERNION, MAVLINK_MSG_ID_SCALED_IMU, MAVLINK_MSG_ID_RAW_IMU,
    MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, MAVLINK_MSG_ID_BATTERY_STATUS};

/* SET_MESSAGE_INTERVAL sets the stream's SR_* parameter (not saved by itself). */
static void message_interval(QzNode *n, const QzCommand *c)
{
    int sr = qz_params_find("SR_HEARTBEAT");
    for (int s = 0; s < QZ_STREAM_COUNT && sr >= 0; s++) {
        if (c->param[0] == (float)kStreamMsg[s]) {
            QzParamInfo info;
            qz_params_info((size_t)(sr + s), &info);
            float us = c->param[1];
            float hz = us < 0.0f ? 0.0f : (us == 0.0f ? info.default_value : 1e6f / us);
            QzText why;
            bool ok = qz_node_param_change(n, (size_t)(sr + s), hz, false, &why) == QZ_OK;
            ack(n, c, ok ? MAV_RESULT_ACCEPTED : MAV_RESULT_DENIED);
            if (!ok) {
                say(n, MAV_SEVERITY_WARNING, why.s);
            }
            return;
        }
    }
    ack(n, c, MAV_RESULT_DENIED);
}

/* DO_SET_MODE: param1 carries MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, param2 the QzFlightMode. The mode
 * is accepted at any time (it applies when armed); an unknown one is denied and changes nothing. */
/* DO_SET_MODE: param1 the base mode flags, param2 our custom mode, param3 a sub-mode, which we
 * have none of. PX4's clients put its sub-mode there (MAVSDK's hold() is main 4 AUTO, sub 3
 * LOITER; return_to_launch() main 4, sub 5), and main 4 is also our RATE: without the check a
 * "hold" was ACCEPTED and flew acro. Anything but one of ours with sub-mode 0 is refused, named. */
static void set_mode(QzNode *n, const QzCommand *c)
{
    const float mode = c->param[1];
    const bool custom = ((uint32_t)c->param[0] & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED) != 0u;
    if (custom && c->param[2] == 0.0f &&
        (mode == (float)QZ_FLIGHT_OPEN_LOOP || mode == (float)QZ_FLIGHT_STABILIZED || mode == (float)QZ_FLIGHT_RATE)) {
        n->flight_mode = (uint8_t)mode;
        ack(n, c, MAV_RESULT_ACCEPTED);
        return;
    }
    QzText t;
    qz_text_init(&t);
    qz_text_str(&t, "Mode refused: ");
    qz_text_str(&t, custom ? "custom " : "base mode only ");
    qz_text_fixed(&t, mode, 0);
    if (c->param[2] != 0.0f) {
        qz_text_str(&t, " sub ");
        qz_text_fixed(&t, c->param[2], 0);
    }
    qz_text_str(&t, " (ours: 0, 3, 4)"); /* within STATUSTEXT's 50 characters */
    say(n, MAV_SEVERITY_WARNING, t.s);
    ack(n, c, MAV_RESULT_DENIED);
}

void qz_node_command(QzNode *n, const QzCommand *c, uint64_t time_us)
{
    switch (c->command) {
    case MAV_CMD_COMPONENT_ARM_DISARM: arm_disarm(n, c, time_us); break;
    case MAV_CMD_DO_FLIGHTTERMINATION:
        if (c->param[0] > 0.5f) {
            kill_motors(n, "Kill: flight termination");
        }
        ack(n, c, MAV_RESULT_ACCEPTED);
        break;
    case MAV_CMD_DO_MOTOR_TEST: motor_test(n, c, time_us); break;
    case MAV_CMD_DO_SET_MODE: set_mode(n, c); break;
    case MAV_CMD_PREFLIGHT_CALIBRATION: calibration(n, c, time_us); break;
    case MAV_CMD_REQUEST_MESSAGE: request_message(n, c, c->param[0]); break;
    case MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: request_message(n, c, (float)MAVLINK_MSG_ID_AUTOPILOT_VERSION); break;
    case MAV_CMD_SET_MESSAGE_INTERVAL: message_interval(n, c); break;
    default: ack(n, c, MAV_RESULT_UNSUPPORTED); break;
    }
}
