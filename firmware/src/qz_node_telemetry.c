/*
 * The messages the node can send by id: the telemetry streams (the first QZ_STREAM_COUNT rows of
 * kMessages, in QzTelemetryStream order) and AUTOPILOT_VERSION, packed from this tick's inputs
 * and outputs. Units at this edge are MAVLink's: mG, mrad/s, mV, cA, us.
 */
#include "qz_node_telemetry.h"
#include "quetzal/qz_units.h"

#include <math.h>

/* Rounded and saturated to int16 (NaN: 0), without a libm call. */
static int16_t i16(float x)
{
    if (!(x == x)) {
        return 0;
    }
    x = x > 32767.0f ? 32767.0f : (x < -32767.0f ? -32767.0f : x);
    return (int16_t)(x >= 0.0f ? x + 0.5f : x - 0.5f);
}

static uint16_t millivolts(float v)
{
    if (!(v > 0.0f) || !(v < 1e6f)) {
        return UINT16_MAX; /* unknown */
    }
    float mv = v * 1000.0f + 0.5f;
    return mv >= 65534.0f ? (uint16_t)65534u : (uint16_t)mv;
}

static int16_t centiamps(float a) { return isfinite(a) ? i16(a * 100.0f) : (int16_t)-1; }

static uint32_t boot_ms(const QzTxContext *c) { return (uint32_t)((c->in->time_us - c->n->boot_us) / 1000u); }

/* MAV_STATE for HEARTBEAT. */
static uint8_t system_status(const QzNode *node, const QzNodeOutputs *out)
{
    if (!out->vehicle.armed) {
        return MAV_STATE_STANDBY;
    }
    uint32_t faults = QZ_VEHICLE_GYRO_SATURATED | QZ_VEHICLE_ACC_SATURATED | QZ_VEHICLE_ATTITUDE_SINGULAR;
    return (!out->link_ok || (node->last_flags & faults) != 0u) ? MAV_STATE_CRITICAL : MAV_STATE_ACTIVE;
}

static void heartbeat(QzTxContext *c)
{
    uint8_t base = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
    if (c->out->vehicle.armed) {
        base |= MAV_MODE_FLAG_SAFETY_ARMED;
    }
    mavlink_msg_heartbeat_pack_status(c->l->system_id, QZ_COMPONENT_ID, &c->l->tx_status, &c->l->tx_msg,
                                      MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_GENERIC, base, c->out->custom_mode,
                                      system_status(c->n, c->out));
}

static void sys_status(QzTxContext *c)
{
    const QzVehicleOutputs *vo = &c->out->vehicle;
    /* PREARM_CHECK healthy exactly when the supervisor would grant an arm now (always when armed):
     * what MAVSDK's is_armable and QGroundControl's ready indicator read. */
    uint32_t present = MAV_SYS_STATUS_SENSOR_3D_GYRO | MAV_SYS_STATUS_SENSOR_3D_ACCEL |
                       MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | MAV_SYS_STATUS_AHRS | MAV_SYS_STATUS_PREARM_CHECK;
    uint32_t health = MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS;
    health |= vo->decision.arm_blocker < 0 ? (uint32_t)MAV_SYS_STATUS_PREARM_CHECK : 0u;
    health |= vo->imu.gyro.saturated == 0u ? MAV_SYS_STATUS_SENSOR_3D_GYRO : 0u;
    health |= vo->imu.acc.saturated == 0u ? MAV_SYS_STATUS_SENSOR_3D_ACCEL : 0u;
    health |= vo->estimate.converged ? MAV_SYS_STATUS_AHRS : 0u;
    uint16_t mv = millivolts(c->in->battery_v);
    if (mv != UINT16_MAX) {
        present |= MAV_SYS_STATUS_SENSOR_BATTERY;
        health |= MAV_SYS_STATUS_SENSOR_BATTERY;
    }
    uint32_t crc = c->l->stats.rx_crc_errors;
    mavlink_msg_sys_status_pack_status(c->l->system_id, QZ_COMPONENT_ID, &c->l->tx_status, &c->l->tx_msg,
                                       present, present, health, 0u, mv, centiamps(c->in->battery_a), -1,
                                       0u, crc > 65535u ? (uint16_t)65535u : (uint16_t)crc, 0u, 0u, 0u, 0u,
                                       0u, 0u, 0u);
}

static QzVec3 body_rate(const QzVehicleOutputs *vo)
{
    return (QzVec3){vo->imu.gyro.rate.x - vo->estimate.gyro_bias.x, vo->imu.gyro.rate.y - vo->estimate.gyro_bias.y,
                    vo->imu.gyro.rate.z - vo->estimate.gyro_bias.z};
}

static void attitude(QzTxContext *c)
{
    QzEuler e = qz_quat_to_euler(c->out->vehicle.estimate.q);
    QzVec3 w = body_rate(&c->out->vehicle);
    mavlink_msg_attitude_pack_status(c->l->system_id, QZ_COMPONENT_ID, &c->l->tx_status, &c->l->tx_msg,
                                     boot_ms(c), e.phi, e.theta, e.psi, w.x, w.y, w.z);
}

static void attitude_quaternion(QzTxContext *c)
{
    QzQuat q = c->out->vehicle.estimate.q;
    QzVec3 w = body_rate(&c->out->vehicle);
    const float no_offset[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    mavlink_msg_attitude_quaternion_pack_status(c->l->system_id, QZ_COMPONENT_ID, &c->l->tx_status,
                                                &c->l->tx_msg, boot_ms(c), q.w, q.x, q.y, q.z, w.x, w.y,
                                                w.z, no_offset);
}

static void scaled_imu(QzTxContext *c)
{
    const QzVehicleOutputs *vo = &c->out->vehicle;
    const float mg = 1000.0f / QZ_G_MPS2; /* specific force, FRD: about -1000 mG on z at rest */
    mavlink_msg_scaled_imu_pack_status(c->l->system_id, QZ_COMPONENT_ID, &c->l->tx_status, &c->l->tx_msg,
                                       boot_ms(c), i16(vo->imu.acc.rate.x * mg), i16(vo->imu.acc.rate.y * mg),
                                       i16(vo->imu.acc.rate.z * mg), i16(vo->imu.gyro.rate.x * 1000.0f),
                                       i16(vo->imu.gyro.rate.y * 1000.0f), i16(vo->imu.gyro.rate.z * 1000.0f), 0, 0,
                                       0, 0);
}

static void raw_imu(QzTxContext *c)
{
    const uint16_t *g = c->in->gyro_counts, *a = c->in->acc_counts;
    mavlink_msg_raw_imu_pack_status(c->l->system_id, QZ_COMPONENT_ID, &c->l->tx_status, &c->l->tx_msg,
                                    c->in->time_us, (int16_t)(a[0] & 0x7FFF), (int16_t)(a[1] & 0x7FFF),
                                    (int16_t)(a[2] & 0x7FFF), (int16_t)(g[0] & 0x7FFF),
                                    (int16_t)(g[1] & 0x7FFF), (int16_t)(g[2] & 0x7FFF), 0, 0, 0, 0u, 0);
}

static void servo_output_raw(QzTxContext *c)
{
    uint16_t us[QZ_MOTOR_COUNT];
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        float p = c->out->vehicle.esc.pulse_us[i];
        us[i] = p > 0.0f && p < 65535.0f ? (uint16_t)(p + 0.5f) : (uint16_t)0u;
    }
    mavlink_msg_servo_output_raw_pack_status(c->l->system_id, QZ_COMPONENT_ID, &c->l->tx_status,
                                             &c->l->tx_msg, (uint32_t)c->in->time_us, 0u, us[0], us[1], us[2],
                                             us[3], 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u);
}

static void battery_status(QzTxContext *c)
{
    uint16_t cells[MAVLINK_MSG_BATTERY_STATUS_FIELD_VOLTAGES_LEN];
    uint16_t ext[MAVLINK_MSG_BATTERY_STATUS_FIELD_VOLTAGES_EXT_LEN] = {0};
    for (size_t i = 0; i < MAVLINK_MSG_BATTERY_STATUS_FIELD_VOLTAGES_LEN; i++) {
        cells[i] = UINT16_MAX;
    }
    cells[0] = millivolts(c->in->battery_v); /* the pack's total: cells are not measured */
    mavlink_msg_battery_status_pack_status(c->l->system_id, QZ_COMPONENT_ID, &c->l->tx_status,
                                           &c->l->tx_msg, 0u, MAV_BATTERY_FUNCTION_ALL, MAV_BATTERY_TYPE_LIPO,
                                           INT16_MAX, cells, centiamps(c->in->battery_a), -1, -1, -1, 0,
                                           MAV_BATTERY_CHARGE_STATE_UNDEFINED, ext, 0u, 0u);
}

static void autopilot_version(QzTxContext *c)
{
    const uint8_t none[8] = {0};
    const uint8_t uid2[MAVLINK_MSG_AUTOPILOT_VERSION_FIELD_UID2_LEN] = {0};
    /* MISSION_INT: the mission protocol's INT messages are what it answers (MISSION_REQUEST_INT,
     * and an upload refused with MAV_MISSION_UNSUPPORTED: it keeps no mission); MAVSDK refused even
     * to ask without it. */
    uint64_t caps = MAV_PROTOCOL_CAPABILITY_MAVLINK2 | MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST |
                    MAV_PROTOCOL_CAPABILITY_COMMAND_INT | MAV_PROTOCOL_CAPABILITY_MISSION_INT;
    uint32_t version = (0u << 24) | (1u << 16) | (0u << 8) | FIRMWARE_VERSION_TYPE_DEV; /* 0.1.0 */
    mavlink_msg_autopilot_version_pack_status(c->l->system_id, QZ_COMPONENT_ID, &c->l->tx_status,
                                              &c->l->tx_msg, caps, version, 0u, 0u, 0u, none, none, none, 0u,
                                              0u, c->l->system_id, uid2);
}

/* Frame bound and packer of every message the node can send by id (REQUEST_MESSAGE, streams). */
static const struct {
    uint32_t msgid;
    uint8_t len;
    void (*pack)(QzTxContext *c);
} kMessages[] = {
    {MAVLINK_MSG_ID_HEARTBEAT, MAVLINK_MSG_ID_HEARTBEAT_LEN, heartbeat},
    {MAVLINK_MSG_ID_SYS_STATUS, MAVLINK_MSG_ID_SYS_STATUS_LEN, sys_status},
    {MAVLINK_MSG_ID_ATTITUDE, MAVLINK_MSG_ID_ATTITUDE_LEN, attitude},
    {MAVLINK_MSG_ID_ATTITUDE_QUATERNION, MAVLINK_MSG_ID_ATTITUDE_QUATERNION_LEN, attitude_quaternion},
    {MAVLINK_MSG_ID_SCALED_IMU, MAVLINK_MSG_ID_SCALED_IMU_LEN, scaled_imu},
    {MAVLINK_MSG_ID_RAW_IMU, MAVLINK_MSG_ID_RAW_IMU_LEN, raw_imu},
    {MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, MAVLINK_MSG_ID_SERVO_OUTPUT_RAW_LEN, servo_output_raw},
    {MAVLINK_MSG_ID_BATTERY_STATUS, MAVLINK_MSG_ID_BATTERY_STATUS_LEN, battery_status},
    {MAVLINK_MSG_ID_AUTOPILOT_VERSION, MAVLINK_MSG_ID_AUTOPILOT_VERSION_LEN, autopilot_version},
};
enum { kMessageCount = sizeof kMessages / sizeof kMessages[0] };
/* kMessages' first rows are the streams, in QzTelemetryStream order. */
_Static_assert((int)QZ_STREAM_COUNT < (int)kMessageCount, "every telemetry stream needs a kMessages row");

bool qz_node_can_send(uint32_t msgid)
{
    for (size_t i = 0; i < kMessageCount; i++) {
        if (kMessages[i].msgid == msgid) {
            return true;
        }
    }
    return false;
}

bool qz_node_send_row(QzTxContext *c, size_t row)
{
    if (!qz_link_room(c->l, c->tx, kMessages[row].len)) {
        return false;
    }
    kMessages[row].pack(c);
    qz_link_emit(c->l, c->tx);
    return true;
}

bool qz_node_send_by_id(QzTxContext *c, uint32_t msgid)
{
    for (size_t i = 0; i < kMessageCount; i++) {
        if (kMessages[i].msgid == msgid) {
            return qz_node_send_row(c, i);
        }
    }
    return true; /* nothing to send: not an error that should block the queue */
}

