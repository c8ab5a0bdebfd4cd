/* What follows the vehicle tick (qz_node_report.c). Private to the core. */
#ifndef QZ_NODE_REPORT_H
#define QZ_NODE_REPORT_H

#include <stdint.h>

#include "qz_node_reply.h"

void qz_node_after_step(QzNode *node, uint64_t time_us, QzVehicleOutputs *vo);

#endif
