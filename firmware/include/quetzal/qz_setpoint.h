/*
 * The ground's demand, checked (the paper's speed command and the sticks): what the supervisor
 * and the flight controller take from the ground station this tick.
 */
#ifndef QZ_SETPOINT_H
#define QZ_SETPOINT_H

#include "qz_stages.h"

void qz_setpoint_update(const QzVehicleInputs *in, QzSetpoint *out);

#endif
