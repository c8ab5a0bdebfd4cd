/*
 * Everything the node sends, in priority order within the tick's tx room: the HEARTBEAT when
 * due, the queued replies (ACKs, PARAM_VALUEs, requested messages), the STATUSTEXTs, the
 * parameter list being streamed, then the telemetry streams at their SR_* rates. A frame that
 * does not fit waits for the next tick; the schedule runs on tick time, not tick counts.
 */
#include "qz_node_tx.h"
#include "qz_node_telemetry.h"

#include <string.h>

static bool param_value(QzTxContext *c, size_t index)
{
    QzParamInfo info;
    if (qz_params_describe(index, &info) != QZ_OK) {
        return true;
    }
    if (!qz_link_room(c->l, c->tx, MAVLINK_MSG_ID_PARAM_VALUE_LEN)) {
        return false;
    }
    /* MAVLink's param_id is 16 bytes, NUL-terminated only when shorter: copy at most 16. */
    char id[MAVLINK_MSG_PARAM_VALUE_FIELD_PARAM_ID_LEN] = {0};
    size_t len = strlen(info.name);
    memcpy(id, info.name, len < sizeof id ? len : sizeof id);
    /* INT32 values are sent C-cast (the float holds the integer), as AUTOPILOT_VERSION says. */
    uint8_t type = info.type == QZ_PARAM_INT32 ? MAV_PARAM_TYPE_INT32 : MAV_PARAM_TYPE_REAL32;
    mavlink_msg_param_value_pack_status(c->l->system_id, QZ_COMPONENT_ID, &c->l->tx_status, &c->l->tx_msg,
                                        id, c->n->params.value[index], type, (uint16_t)qz_params_count(),
                                        (uint16_t)index);
    qz_link_emit(c->l, c->tx);
    return true;
}

static bool reply(QzTxContext *c, const QzReply *r)
{
    QzLinkState *l = c->l;
    uint8_t payload[MAVLINK_MSG_FILE_TRANSFER_PROTOCOL_FIELD_PAYLOAD_LEN] = {0};
    switch (r->kind) {
    case QZ_REPLY_PARAM_VALUE: return param_value(c, r->c);
    case QZ_REPLY_MESSAGE: return qz_node_send_by_id(c, r->c);
    case QZ_REPLY_ACK:
        if (!qz_link_room(l, c->tx, MAVLINK_MSG_ID_COMMAND_ACK_LEN)) {
            return false;
        }
        mavlink_msg_command_ack_pack_status(l->system_id, QZ_COMPONENT_ID, &l->tx_status, &l->tx_msg, r->c, r->a,
                                            r->b, 0, r->target_system, r->target_component);
        break;
    case QZ_REPLY_MISSION_COUNT:
        if (!qz_link_room(l, c->tx, MAVLINK_MSG_ID_MISSION_COUNT_LEN)) {
            return false;
        }
        mavlink_msg_mission_count_pack_status(l->system_id, QZ_COMPONENT_ID, &l->tx_status, &l->tx_msg,
                                              r->target_system, r->target_component, 0u, r->a);
        break;
    case QZ_REPLY_FTP_NAK:
        if (!qz_link_room(l, c->tx, MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL_LEN)) {
            return false;
        }
        payload[0] = (uint8_t)((r->c + 1u) & 0xFFu); /* seq: the request's + 1 */
        payload[1] = (uint8_t)(((r->c + 1u) >> 8) & 0xFFu);
        payload[2] = r->b;
        payload[3] = MAV_FTP_OPCODE_NAK;
        payload[4] = 1u; /* size: the error code */
        payload[5] = r->d;
        payload[12] = r->a;
        mavlink_msg_file_transfer_protocol_pack_status(l->system_id, QZ_COMPONENT_ID, &l->tx_status, &l->tx_msg,
                                                       0u, r->target_system, r->target_component, payload);
        break;
    case QZ_REPLY_MISSION_ACK:
        if (!qz_link_room(l, c->tx, MAVLINK_MSG_ID_MISSION_ACK_LEN)) {
            return false;
        }
        mavlink_msg_mission_ack_pack_status(l->system_id, QZ_COMPONENT_ID, &l->tx_status, &l->tx_msg,
                                            r->target_system, r->target_component, r->b, r->a);
        break;
    case QZ_REPLY_PING:
        if (!qz_link_room(l, c->tx, MAVLINK_MSG_ID_PING_LEN)) {
            return false;
        }
        mavlink_msg_ping_pack_status(l->system_id, QZ_COMPONENT_ID, &l->tx_status, &l->tx_msg, (uint64_t)r->t1,
                                     (uint32_t)r->t2, r->target_system, r->target_component);
        break;
    case QZ_REPLY_TIMESYNC:
        if (!qz_link_room(l, c->tx, MAVLINK_MSG_ID_TIMESYNC_LEN)) {
            return false;
        }
        mavlink_msg_timesync_pack_status(l->system_id, QZ_COMPONENT_ID, &l->tx_status, &l->tx_msg, r->t1, r->t2);
        break;
    default: return true;
    }
    qz_link_emit(l, c->tx);
    return true;
}

/* The rates' derived values (a division each), on the first tick and whenever a parameter changed. */
static void derive_rates(QzLinkState *l, const QzLinkSettings *ls)
{
    l->streams_on = 0u;
    for (int s = 0; s < QZ_STREAM_COUNT; s++) {
        float hz = ls->rate_hz[s];
        l->period_us[s] = hz > 0.0f ? (uint64_t)(1e6f / hz) : 0u;
        l->streams_on = (uint8_t)(l->streams_on | (hz > 0.0f ? 1u << s : 0u));
    }
}

/* Due streams are sent once; a stream that fell behind restarts its period rather than bursting. */
static bool stream(QzTxContext *c, int s)
{
    QzLinkState *l = c->l;
    uint64_t now = c->in->time_us;
    if ((l->streams_on & (1u << s)) == 0u) {
        l->next_due_us[s] = now;
        return true;
    }
    if (now < l->next_due_us[s]) {
        return true;
    }
    if (!qz_node_send_row(c, (size_t)s)) {
        return false;
    }
    uint64_t period = l->period_us[s];
    l->next_due_us[s] += period;
    if (l->next_due_us[s] <= now) {
        l->next_due_us[s] = now + period;
    }
    return true;
}

/* The streams after the heartbeat, and the earliest time one of them is due: until then (and while
 * no parameter changes) the scan is skipped. A stream that was off counts as having been scanned
 * at every tick meanwhile, which set its next_due_us to the tick's time. */
static void streams(QzTxContext *c)
{
    QzLinkState *l = c->l;
    uint64_t due = UINT64_MAX;
    for (int s = QZ_STREAM_HEARTBEAT + 1; s < QZ_STREAM_COUNT; s++) {
        unsigned bit = 1u << s;
        if ((l->streams_on & l->streams_off & bit) != 0u) {
            l->next_due_us[s] = l->last_tick_us;
        }
        stream(c, s);
        if ((l->streams_on & bit) != 0u && l->next_due_us[s] < due) {
            due = l->next_due_us[s];
        }
    }
    l->streams_off = (uint8_t)~l->streams_on;
    l->streams_due_us = due;
}

static void texts(QzLinkState *l, QzTextQueue *q, QzTx *tx)
{
    const QzTextReply *t;
    while ((t = qz_text_peek(q)) != NULL && qz_link_room(l, tx, MAVLINK_MSG_ID_STATUSTEXT_LEN)) {
        mavlink_msg_statustext_pack_status(l->system_id, QZ_COMPONENT_ID, &l->tx_status, &l->tx_msg,
                                           t->severity, t->text, 0u, 0u);
        qz_link_emit(l, tx);
        qz_text_pop(q);
    }
}

void qz_node_transmit(QzNode *n, const QzNodeInputs *in, const QzNodeOutputs *out, QzTx *tx)
{
    QzTxContext c = {n, qz_node_link(n), in, out, tx};
    QzLinkState *l = c.l;
    bool rescan = !l->schedule_set || l->params_changed;
    if (!l->schedule_set) {
        /* Each stream starts 1 ms after the one before, and keeps that phase (its period restarts
         * only when it falls behind): in a loop of 1 kHz or more no two streams share a tick, so
         * no tick packs every message (at the paper's 10 Hz they all share the one tick). */
        for (int s = 0; s < QZ_STREAM_COUNT; s++) {
            l->next_due_us[s] = in->time_us + 1000u * (uint64_t)s;
        }
        l->schedule_set = true;
    }
    if (rescan) {
        derive_rates(l, &n->link_settings);
    }
    /* An arm or disarm is announced at once, ahead of the STATUSTEXT that says why. */
    if (out->vehicle.armed != l->hb_armed) {
        l->next_due_us[QZ_STREAM_HEARTBEAT] = in->time_us;
    }
    if (l->next_due_us[QZ_STREAM_HEARTBEAT] <= in->time_us && stream(&c, QZ_STREAM_HEARTBEAT)) {
        l->hb_armed = out->vehicle.armed;
    }
    /* What the vehicle says of itself first (a failsafe must get through a flood of requests), then
     * the replies, then the answers in words to what came in. */
    if (l->texts.count > 0u) {
        texts(l, &l->texts, tx);
    }
    while (l->reply_count > 0u && reply(&c, &l->reply[l->reply_head])) {
        l->reply_head = (uint8_t)((l->reply_head + 1u) % QZ_REPLY_QUEUE);
        l->reply_count--;
    }
    if (l->notices.count > 0u) {
        texts(l, &l->notices, tx);
    }
    while (l->param_list_next >= 0 && param_value(&c, (size_t)l->param_list_next)) {
        l->param_list_next++;
        if ((size_t)l->param_list_next >= qz_params_count()) {
            l->param_list_next = -1;
        }
    }
    if (rescan || in->time_us >= l->streams_due_us) {
        streams(&c);
    }
    l->last_tick_us = in->time_us;
}
