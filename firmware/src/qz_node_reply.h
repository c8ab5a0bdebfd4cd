/*
 * The node's answers, the leaf every other node module uses: the COMMAND_ACK, the rejection of an
 * unsigned state-changing message, who a message is for and who its reply goes to. Private to
 * the core (src/), like every qz_node_*.h: the public face is quetzal/qz_node.h.
 */
#ifndef QZ_NODE_REPLY_H
#define QZ_NODE_REPLY_H

#include <stdbool.h>
#include <stdint.h>

#include "qz_link_priv.h"
#include "quetzal/qz_node.h"

/* MAVLink's "force" value of COMPONENT_ARM_DISARM param2. */
#define QZ_ARM_FORCE_MAGIC 21196.0f

static inline QzLinkState *qz_node_link(QzNode *node) { return qz_link_state(&node->link); }

/* The sender of a message, as the target of its reply. */
static inline QzReply qz_reply_to(const mavlink_message_t *msg, uint8_t kind)
{
    QzReply r = {kind, msg->sysid, msg->compid, 0, 0, 0, 0, 0, 0};
    return r;
}

/* A message addressed to us (or to everyone). */
bool qz_node_for_us(const QzNode *node, uint8_t target_system, uint8_t target_component);

/* Queues a COMMAND_ACK. */
void qz_node_ack(QzNode *node, uint16_t command, uint8_t result, uint8_t progress, uint8_t system,
                 uint8_t component);

/* An unsigned state-changing message while signing is on: counted, and said now and then. */
void qz_node_reject_unsigned(QzNode *node, const char *what, uint64_t time_us);

#endif
