/* The node's transmission of one tick (qz_node_tx.c): the schedule and the priorities. Private. */
#ifndef QZ_NODE_TX_H
#define QZ_NODE_TX_H

#include "qz_node_reply.h"

/* This tick's frames: heartbeat when due, the vehicle's texts, replies, answers, the parameter
 * list, telemetry, in that priority, as far as tx has room. */
void qz_node_transmit(QzNode *node, const QzNodeInputs *in, const QzNodeOutputs *out, QzTx *tx);

#endif
