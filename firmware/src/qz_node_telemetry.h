/* The node's telemetry messages, packed (qz_node_telemetry.c). Private to the core. */
#ifndef QZ_NODE_TELEMETRY_H
#define QZ_NODE_TELEMETRY_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "qz_node_reply.h"

/* What the senders of one tick share. */
typedef struct {
    QzNode *n;
    QzLinkState *l;
    const QzNodeInputs *in;
    const QzNodeOutputs *out;
    QzTx *tx;
} QzTxContext;

/* Packs row `row` of the message table (the streams first, in QzTelemetryStream order) when tx
 * has room; false when it has not. */
bool qz_node_send_row(QzTxContext *c, size_t row);
/* The same by message id (true, nothing sent, for an id not in the table). */
bool qz_node_send_by_id(QzTxContext *c, uint32_t msgid);
/* Whether a message id is one REQUEST_MESSAGE can ask for. */
bool qz_node_can_send(uint32_t msgid);

#endif
