/*
 * Received messages, one at a time in arrival order (see docs/link.md for the list).
 *
 * Signing policy: with a key set, an unsigned message that would change state (a command, a
 * parameter set, manual control) is rejected and counted; read-only requests (parameter reads,
 * the mission count, FTP) are answered either way. An unsigned ground heartbeat is not rejected
 * but does not keep the link alive either, so it cannot hold off the failsafe.
 */
#include "qz_node_rx.h"
#include "qz_node_commands.h"
#include "qz_node_params.h"

#include <string.h>

/* MAVLink FTP payload header offsets (mavlink.io services/ftp). */
enum { FTP_SEQ = 0, FTP_SESSION = 2, FTP_OPCODE = 3, FTP_SIZE = 4, FTP_REQ_OPCODE = 5, FTP_DATA = 12 };

static float axis(int16_t v, float lo)
{
    if (v == INT16_MAX) { /* "this axis is invalid" */
        return 0.0f;
    }
    float x = (float)v * 1e-3f;
    return x < lo ? lo : (x > 1.0f ? 1.0f : x);
}

static void manual_control(QzNode *n, const mavlink_message_t *msg, bool auth, uint64_t time_us)
{
    mavlink_manual_control_t mc;
    mavlink_msg_manual_control_decode(msg, &mc);
    if (!qz_node_for_us(n, mc.target, MAV_COMP_ID_ALL)) {
        return;
    }
    if (!auth) {
        qz_node_reject_unsigned(n, "MANUAL_CONTROL", time_us);
        return;
    }
    n->last_ground_us = time_us;
    n->has_ground = true;
    n->last_command_us = time_us;
    n->has_command = true;
    /* z is the paper's speed command: 0..1000 -> throttle 0..1 to all motors. */
    if (mc.z != INT16_MAX) {
        n->throttle = axis(mc.z, 0.0f);
    }
    n->stick_x = axis(mc.x, -1.0f);
    n->stick_y = axis(mc.y, -1.0f);
    n->stick_r = axis(mc.r, -1.0f);
}

static void command(QzNode *n, const mavlink_message_t *msg, bool auth, uint64_t time_us)
{
    QzCommand c;
    uint8_t ts, tc;
    if (msg->msgid == MAVLINK_MSG_ID_COMMAND_LONG) {
        mavlink_command_long_t m;
        mavlink_msg_command_long_decode(msg, &m);
        c = (QzCommand){m.command, {m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7},
                        msg->sysid, msg->compid};
        ts = m.target_system;
        tc = m.target_component;
    } else {
        mavlink_command_int_t m;
        mavlink_msg_command_int_decode(msg, &m);
        c = (QzCommand){m.command, {m.param1, m.param2, m.param3, m.param4, (float)m.x, (float)m.y, m.z},
                        msg->sysid, msg->compid};
        ts = m.target_system;
        tc = m.target_component;
    }
    if (!qz_node_for_us(n, ts, tc)) {
        return;
    }
    if (!auth) {
        qz_node_reject_unsigned(n, "command", time_us);
        qz_node_ack(n, c.command, MAV_RESULT_DENIED, 0u, c.source_system, c.source_component);
        return;
    }
    qz_node_link(n)->sign_save_soon = true; /* a signed command is what a replay would be after */
    qz_node_command(n, &c, time_us);
}

static void mission_request_list(QzNode *n, const mavlink_message_t *msg)
{
    mavlink_mission_request_list_t m;
    mavlink_msg_mission_request_list_decode(msg, &m);
    if (!qz_node_for_us(n, m.target_system, m.target_component)) {
        return;
    }
    QzReply r = qz_reply_to(msg, QZ_REPLY_MISSION_COUNT);
    r.a = m.mission_type;
    qz_link_reply(qz_node_link(n), &r);
}

/* Every FTP request gets a NAK, so a ground station that tries FTP first (MAVProxy's parameter
 * download) falls back to the parameter protocol at once instead of timing out. */
static void ftp(QzNode *n, const mavlink_message_t *msg)
{
    mavlink_file_transfer_protocol_t m;
    mavlink_msg_file_transfer_protocol_decode(msg, &m);
    if (m.target_network != 0u || !qz_node_for_us(n, m.target_system, m.target_component)) {
        return;
    }
    uint8_t opcode = m.payload[FTP_OPCODE];
    if (opcode == MAV_FTP_OPCODE_ACK || opcode == MAV_FTP_OPCODE_NAK) {
        return; /* never answer an answer */
    }
    QzReply r = qz_reply_to(msg, QZ_REPLY_FTP_NAK);
    r.c = (uint16_t)(m.payload[FTP_SEQ] | (m.payload[FTP_SEQ + 1] << 8));
    r.b = m.payload[FTP_SESSION];
    r.d = opcode;
    r.a = (opcode == MAV_FTP_OPCODE_OPENFILERO || opcode == MAV_FTP_OPCODE_LISTDIRECTORY)
              ? MAV_FTP_ERR_FILENOTFOUND
              : MAV_FTP_ERR_UNKNOWNCOMMAND;
    qz_link_reply(qz_node_link(n), &r);
}

/* The mission protocol, honestly: no mission is kept, so an upload is refused (UNSUPPORTED), a
 * clear of the empty mission succeeds, and no item can be asked for (the count is 0). */
static void mission_ack(QzNode *n, const mavlink_message_t *msg, uint8_t ts, uint8_t tc, uint8_t type,
                        uint8_t result)
{
    if (!qz_node_for_us(n, ts, tc)) {
        return;
    }
    QzReply r = qz_reply_to(msg, QZ_REPLY_MISSION_ACK);
    r.a = type;
    r.b = result;
    qz_link_reply(qz_node_link(n), &r);
}

static void mission(QzNode *n, const mavlink_message_t *msg)
{
    switch (msg->msgid) {
    case MAVLINK_MSG_ID_MISSION_COUNT: {
        mavlink_mission_count_t m;
        mavlink_msg_mission_count_decode(msg, &m);
        mission_ack(n, msg, m.target_system, m.target_component, m.mission_type, MAV_MISSION_UNSUPPORTED);
        break;
    }
    case MAVLINK_MSG_ID_MISSION_CLEAR_ALL: {
        mavlink_mission_clear_all_t m;
        mavlink_msg_mission_clear_all_decode(msg, &m);
        mission_ack(n, msg, m.target_system, m.target_component, m.mission_type, MAV_MISSION_ACCEPTED);
        break;
    }
    case MAVLINK_MSG_ID_MISSION_REQUEST_INT: {
        mavlink_mission_request_int_t m;
        mavlink_msg_mission_request_int_decode(msg, &m);
        mission_ack(n, msg, m.target_system, m.target_component, m.mission_type, MAV_MISSION_INVALID_SEQUENCE);
        break;
    }
    default: break;
    }
}

/* PING (a request has target 0) and TIMESYNC (a request has tc1 0): answered at once, so a ground
 * station can measure the link's round trip and align its clock (and its logs) with ours. */
static void ping(QzNode *n, const mavlink_message_t *msg)
{
    mavlink_ping_t m;
    mavlink_msg_ping_decode(msg, &m);
    if (m.target_system != 0u) {
        return; /* an answer to someone's request, not a request */
    }
    QzReply r = qz_reply_to(msg, QZ_REPLY_PING);
    r.t1 = (int64_t)m.time_usec;
    r.t2 = (int64_t)m.seq;
    qz_link_reply(qz_node_link(n), &r);
}

static void timesync(QzNode *n, const mavlink_message_t *msg, uint64_t time_us)
{
    mavlink_timesync_t m;
    mavlink_msg_timesync_decode(msg, &m);
    if (m.tc1 != 0) {
        return;
    }
    QzReply r = qz_reply_to(msg, QZ_REPLY_TIMESYNC);
    r.t1 = (int64_t)((time_us - n->boot_us) * 1000u);
    r.t2 = m.ts1;
    qz_link_reply(qz_node_link(n), &r);
}

void qz_node_handle(QzNode *n, const mavlink_message_t *msg, bool auth, uint64_t time_us)
{
    if (msg->sysid == qz_link_cstate(&n->link)->system_id) {
        return; /* our own frames, echoed back by a loop in the network */
    }
    switch (msg->msgid) {
    case MAVLINK_MSG_ID_HEARTBEAT:
        if (auth && mavlink_msg_heartbeat_get_type(msg) == MAV_TYPE_GCS) {
            n->last_ground_us = time_us;
            n->has_ground = true;
        }
        break;
    case MAVLINK_MSG_ID_MANUAL_CONTROL:
        manual_control(n, msg, auth, time_us);
        break;
    case MAVLINK_MSG_ID_COMMAND_LONG:
    case MAVLINK_MSG_ID_COMMAND_INT:
        command(n, msg, auth, time_us);
        break;
    case MAVLINK_MSG_ID_PARAM_REQUEST_LIST:
        qz_node_param_request_list(n, msg);
        break;
    case MAVLINK_MSG_ID_PARAM_REQUEST_READ:
        qz_node_param_request_read(n, msg);
        break;
    case MAVLINK_MSG_ID_PARAM_SET:
        qz_node_param_set(n, msg, auth, time_us);
        break;
    case MAVLINK_MSG_ID_MISSION_REQUEST_LIST:
        mission_request_list(n, msg);
        break;
    case MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL:
        ftp(n, msg);
        break;
    case MAVLINK_MSG_ID_MISSION_COUNT:
    case MAVLINK_MSG_ID_MISSION_CLEAR_ALL:
    case MAVLINK_MSG_ID_MISSION_REQUEST_INT:
        mission(n, msg);
        break;
    case MAVLINK_MSG_ID_PING:
        ping(n, msg);
        break;
    case MAVLINK_MSG_ID_TIMESYNC:
        timesync(n, msg, time_us);
        break;
    default:
        break;
    }
}
