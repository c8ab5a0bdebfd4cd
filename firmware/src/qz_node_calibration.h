/* The on-board gyro bias calibration (qz_node_calibration.c). Private to the core. */
#ifndef QZ_NODE_CALIBRATION_H
#define QZ_NODE_CALIBRATION_H

#include <stdint.h>

#include "qz_node_reply.h"

/* Starts a (new) still window. */
void qz_node_calibration_window(QzGyroCalibration *cal, uint64_t time_us);
/* One disarmed tick's sample into the window; ends the calibration when it has its answer. */
void qz_node_calibration_tick(QzNode *node, uint64_t time_us, const QzVehicleOutputs *vo);
/* Ends the calibration with its final COMMAND_ACK (result a MAV_RESULT). */
void qz_node_calibration_finish(QzNode *node, uint8_t result);

#endif
