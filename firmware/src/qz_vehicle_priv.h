/* Inside the vehicle tick: the supervisor's glue (qz_vehicle_safety.c), shared with qz_vehicle.c. */
#ifndef QZ_VEHICLE_PRIV_H
#define QZ_VEHICLE_PRIV_H

#include <stdint.h>

#include "quetzal/qz_vehicle.h"

/* Gathers this tick's facts and requests, steps the supervisor, sets v->armed and out->armed,
 * out->supervisor and out->gyro_calibrated, and adds QZ_VEHICLE_ARM_REFUSED / _GYRO_STUCK. */
void qz_vehicle_supervise(QzVehicle *v, const QzVehicleInputs *in, float throttle, QzVehicleOutputs *out,
                          uint32_t *flags);

/* While the supervisor runs a motor test: that motor at its capped throttle, the others at the stop
 * pulse (call after the tick's ESC output). */
void qz_vehicle_apply_motor_test(const QzVehicle *v, QzVehicleOutputs *out);

#endif
