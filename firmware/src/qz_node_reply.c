/* The node's answers (qz_node_reply.h). */
#include "qz_node_reply.h"

bool qz_node_for_us(const QzNode *n, uint8_t target_system, uint8_t target_component)
{
    uint8_t self = qz_link_cstate(&n->link)->system_id;
    return (target_system == 0u || target_system == self) &&
           (target_component == MAV_COMP_ID_ALL || target_component == QZ_COMPONENT_ID);
}

void qz_node_ack(QzNode *n, uint16_t command, uint8_t result, uint8_t progress, uint8_t system,
                 uint8_t component)
{
    QzReply r = {QZ_REPLY_ACK, system, component, result, progress, 0u, command, 0, 0};
    qz_link_reply(qz_node_link(n), &r);
}

/* Counted always; said at most every 5 s, so a flood of them cannot flood the downlink. */
void qz_node_reject_unsigned(QzNode *n, const char *what, uint64_t time_us)
{
    QzLinkState *l = qz_node_link(n);
    l->stats.rx_rejected_unsigned++;
    if (l->unsigned_noticed && time_us - l->unsigned_notice_us < 5000000u) {
        return;
    }
    l->unsigned_noticed = true;
    l->unsigned_notice_us = time_us;
    QzText t;
    qz_text_init(&t);
    qz_text_str(&t, "Rejected unsigned ");
    qz_text_str(&t, what);
    qz_text_str(&t, " (signing is on)");
    qz_link_notice(l, MAV_SEVERITY_WARNING, t.s);
}

