/* Received messages, dispatched (qz_node_rx.c). Private to the core. */
#ifndef QZ_NODE_RX_H
#define QZ_NODE_RX_H

#include <stdbool.h>
#include <stdint.h>

#include "qz_node_reply.h"

/* One received message, in arrival order (authenticated: signed and verified, or signing off). */
void qz_node_handle(QzNode *node, const mavlink_message_t *msg, bool authenticated, uint64_t time_us);

#endif
