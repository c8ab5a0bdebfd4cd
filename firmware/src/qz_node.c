/*
 * The firmware application's tick (see qz_node.h): ground link in, failsafe, vehicle tick,
 * link out. Message handling is in qz_node_rx.c, commands in qz_node_commands.c, the parameter
 * protocol in qz_node_params.c, what follows qz_step in qz_node_outputs.c, and everything sent in
 * qz_node_tx.c and qz_node_telemetry.c.
 */
#include "qz_node_params.h"
#include "qz_node_report.h"
#include "qz_node_rx.h"
#include "qz_node_tx.h"

#include <math.h>
#include <string.h>

QzStatus qz_node_init(QzNode *node, const QzParamStore *store, uint8_t system_id)
{
    if (node == NULL || system_id == 0u) { /* system 0 is MAVLink's broadcast address */
        return QZ_ERR_ARG;
    }
    QzParams params;
    QzVehicleSettings vs;
    QzLinkSettings ls;
    qz_params_defaults(&params);
    if (qz_params_apply(&params, &vs, &ls) != QZ_OK) {
        return QZ_ERR_ARG;
    }
    memset(node, 0, sizeof *node);
    if (qz_vehicle_init(&node->vehicle, &vs) != QZ_OK) {
        return QZ_ERR_ARG;
    }
    node->params = params;
    node->link_settings = ls;
    node->motor_test_motor = -1;
    node->arm_blocker_said = -2;
    if (store != NULL) {
        node->store = *store;
    }
    qz_link_init(qz_node_link(node), system_id);
    qz_node_params_load(node);
    return QZ_OK;
}

QzStatus qz_node_set_signing_key(QzNode *node, const uint8_t *key32, uint64_t timestamp_10us)
{
    if (node == NULL) {
        return QZ_ERR_ARG;
    }
    QzLinkState *l = qz_node_link(node);
    uint64_t floor = 0;
    if (key32 != NULL && node->store.load_sign_time != NULL && node->store.load_sign_time(node->store.ctx, &floor) < 0) {
        floor = 0;
        qz_link_text(l, MAV_SEVERITY_WARNING, "Signing: no stored timestamp; replays possible");
    }
    if (!qz_link_set_key(l, key32, timestamp_10us, floor)) {
        return QZ_ERR_ARG;
    }
    l->saved_10us = floor;
    l->sign_saved_once = false;
    l->sign_save_soon = false;
    return QZ_OK;
}

/* The replay floor to the store: after the first frame accepted, then at most once a second when
 * a signed command or parameter set came (the frames worth replaying), else every
 * QZ_NODE_SIGN_SAVE_S; a flash page takes that for years. */
static void save_sign_time(QzNode *n, uint64_t time_us)
{
    QzLinkState *l = qz_node_link(n);
    if (!l->signing_on || n->store.save_sign_time == NULL || l->newest_10us <= l->saved_10us) {
        return;
    }
    uint64_t wait_us = l->sign_save_soon ? 1000000u : (uint64_t)QZ_NODE_SIGN_SAVE_S * 1000000u;
    if (l->sign_saved_once && time_us - l->sign_saved_us < wait_us) {
        return;
    }
    if (n->store.save_sign_time(n->store.ctx, l->newest_10us) == 0) {
        l->saved_10us = l->newest_10us;
        l->sign_save_failed = false;
    } else if (!l->sign_save_failed) { /* said once per run of failures */
        l->sign_save_failed = true;
        qz_link_text(l, MAV_SEVERITY_WARNING, "Signing: the store failed to save the timestamp");
    }
    l->sign_saved_us = time_us;
    l->sign_saved_once = true;
    l->sign_save_soon = false;
}

QzStatus qz_node_link_stats(const QzNode *node, QzLinkStats *stats)
{
    if (node == NULL || stats == NULL) {
        return QZ_ERR_ARG;
    }
    *stats = qz_link_cstate(&node->link)->stats;
    return QZ_OK;
}

/* The pilot's command stream is live: a MANUAL_CONTROL within FS_CMD_TIMEOUT. */
static bool command_live(const QzNode *n, uint64_t time_us)
{
    return n->has_command && time_us >= n->last_command_us &&
           qz_us_to_s(time_us - n->last_command_us) <= n->link_settings.command_timeout_s;
}

static bool link_ok(const QzNode *n, uint64_t time_us)
{
    if (!n->has_ground || time_us < n->last_ground_us) {
        return n->has_ground;
    }
    return qz_us_to_s(time_us - n->last_ground_us) <= n->link_settings.failsafe_timeout_s;
}

/* Nothing runs on bad arguments: the motors get the stop pulse and the vehicle is disarmed. */
static void safe_outputs(QzNode *node, QzNodeOutputs *out)
{
    if (node == NULL) {
        return;
    }
    node->arm_request = false;
    node->vehicle.armed = false;
    node->motor_test_request = false;
    float idle[QZ_MOTOR_COUNT] = {0.0f, 0.0f, 0.0f, 0.0f};
    const QzVehicleSettings *s = &node->vehicle.settings;
    qz_esc_output_at(&s->esc, false, idle, s->imu_rate_hz, s->timer_clock_hz, s->timer_max_counts,
                     &out->vehicle.esc);
    out->vehicle.estimate.q = (QzQuat){1.0f, 0.0f, 0.0f, 0.0f};
}

/* Every message of this tick's stream bytes, then of each datagram, handled in arrival order. */
static void receive(QzNode *node, const QzNodeInputs *in)
{
    QzLinkState *l = qz_node_link(node);
    size_t pos = 0;
    bool authenticated = false;
    size_t rx_len = in->rx != NULL ? in->rx_len : 0u;
    while (qz_link_next(l, in->rx, rx_len, &pos, false, in->time_us, &authenticated)) {
        qz_node_handle(node, &l->rx_msg, authenticated, in->time_us);
    }
    for (size_t d = 0; d < in->rx_datagram_count; d++) {
        const QzDatagram *dg = &in->rx_datagrams[d];
        pos = 0;
        while (dg->data != NULL && qz_link_next(l, dg->data, dg->len, &pos, true, in->time_us, &authenticated)) {
            qz_node_handle(node, &l->rx_msg, authenticated, in->time_us);
        }
    }
}

static void report_arming(QzNode *n, bool armed)
{
    if (armed != n->was_armed) {
        qz_link_text(qz_node_link(n), MAV_SEVERITY_INFO, armed ? "Armed" : "Disarmed");
    }
    n->was_armed = armed;
}

QzStatus qz_node_step(QzNode *node, const QzNodeInputs *in, QzNodeOutputs *out)
{
    if (out == NULL) {
        safe_outputs(node, &(QzNodeOutputs){0});
        return QZ_ERR_ARG;
    }
    if (node == NULL || in == NULL || in->tx == NULL || in->tx_capacity < QZ_NODE_TX_MIN_CAPACITY ||
        (in->rx == NULL && in->rx_len > 0u) || (in->rx_datagrams == NULL && in->rx_datagram_count > 0u)) {
        memset(out, 0, sizeof *out);
        safe_outputs(node, out);
        return QZ_ERR_ARG;
    }
    /* No memset on the normal path (160 instructions a tick on the M4): qz_step fills every vehicle
     * output, and every node output is set below. */
    QzLinkState *l = qz_node_link(node);
    qz_link_begin_tick(l, in->time_us);
    if (!node->has_boot) {
        node->boot_us = in->time_us;
        node->has_boot = true;
    }
    l->params_changed = false;

    /* The stream is read on a tick without bytes too while a frame is held: such a tick is what
     * ends a frame that stopped halfway (qz_link_frame.c). */
    if (in->rx_len > 0u || in->rx_datagram_count > 0u || l->framer.carry_len > 0u) {
        receive(node, in);
    }

    if (l->signing_on) {
        save_sign_time(node, in->time_us);
    }

    QzVehicleInputs vin;
    vin.time_us = in->time_us;
    memcpy(vin.gyro_counts, in->gyro_counts, sizeof vin.gyro_counts);
    memcpy(vin.acc_counts, in->acc_counts, sizeof vin.acc_counts);
    vin.arm = node->arm_request;
    vin.throttle = node->throttle;
    vin.mode = node->flight_mode;
    /* MANUAL_CONTROL axes: x forward (nose down: negative pitch), y right (positive roll), r yaw. */
    vin.stick[0] = node->stick_y;
    vin.stick[1] = -node->stick_x;
    vin.stick[2] = node->stick_r;
    vin.arm_command = node->arm_ack_pending; /* a new ARM command this tick */
    vin.kill = node->kill_request;
    vin.link_ok = link_ok(node, in->time_us);
    /* The stream is expected once it has flowed while armed (or at the arming tick): a vehicle armed
     * from a ground station that sends no MANUAL_CONTROL (MAVSDK, MAVProxy, QGC without a joystick)
     * flies on the ground station's heartbeat alone, and FS_LINK_TIMEOUT guards it. */
    bool live = command_live(node, in->time_us);
    vin.command_lost = node->command_expected && !live;
    vin.battery_v = in->battery_v;
    vin.gyro_calibrated = node->gyro_calibrated;
    vin.motor_test = node->motor_test_request;
    vin.motor_test_motor = node->motor_test_motor;
    vin.motor_test_throttle = node->motor_test_throttle;
    vin.motor_test_s = node->motor_test_s;
    node->kill_request = false;
    node->motor_test_request = false;
    QzStatus status = qz_step(&node->vehicle, &vin, &out->vehicle);
    qz_node_after_step(node, in->time_us, &out->vehicle);
    node->command_expected = out->vehicle.armed && (node->command_expected || live);
    report_arming(node, out->vehicle.armed);
    node->last_flags = out->vehicle.flags;

    out->link_ok = vin.link_ok;
    out->failsafe = out->vehicle.decision.supervisor.failsafe >= 0;
    out->params_changed = l->params_changed;
    /* Armed: the mode flown (OPEN_LOOP when the one asked for cannot fly). Disarmed: the mode chosen,
     * so a ground station can confirm a mode set before arming. */
    out->custom_mode = node->calibrate_gyro_pending ? QZ_MODE_CALIBRATING
                       : out->vehicle.decision.supervisor.state == QZ_SUP_MOTOR_TEST ? QZ_MODE_MOTOR_TEST
                       : out->vehicle.armed ? (uint32_t)out->vehicle.control.mode
                                            : (uint32_t)node->flight_mode;
    QzTx tx = {in->tx, in->tx_capacity, 0u};
    qz_node_transmit(node, in, out, &tx);
    out->tx_len = tx.len;
    return status;
}
