/* The ground's demand, checked (qz_setpoint.h). */
#include "quetzal/qz_setpoint.h"

#include <math.h>

void qz_setpoint_update(const QzVehicleInputs *in, QzSetpoint *out)
{
    float throttle = in->throttle;
    out->flags = 0;
    if (!isfinite(throttle)) {
        out->flags |= QZ_VEHICLE_THROTTLE_INVALID;
        throttle = 0.0f;
    }
    /* Finite here, so plain compares clamp as fmaxf and fminf would, without two calls. */
    throttle = throttle > 0.0f ? throttle : 0.0f;
    out->throttle = throttle < 1.0f ? throttle : 1.0f;
    out->mode = in->mode;
    for (int i = 0; i < 3; i++) {
        out->stick[i] = in->stick[i];
    }
}
