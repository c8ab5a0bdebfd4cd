/*
 * The flight controller stage: which mode flies, and what it demands of the mixer. OPEN_LOOP is
 * the paper's stand test (one speed command, thrust ~ throttle^2, no torque); STABILIZED and RATE
 * run qz_control (attitude -> rate PID -> torque) every control_divider ticks, holding its torque
 * in between, with a thrust model that maps the same throttle to the same collective when its
 * factor is 1. A closed-loop mode flies only armed, with the controller available at this loop
 * rate and a converged estimate; otherwise OPEN_LOOP, and an armed refusal is flagged.
 */
#ifndef QZ_FLIGHT_H
#define QZ_FLIGHT_H

#include <stdbool.h>
#include <stdint.h>
#include "qz_stages.h"

typedef struct {
    QzControl control;
    bool available;               /* the loop rate allows the controller (see QzControlSettings) */
    uint8_t phase;                /* ticks since the last controller update */
    QzVec3 held_rate_sp, held_torque_nm; /* the controller's last outputs, between its updates */
} QzFlight;

/* QZ_ERR_ARG (f untouched) when the control settings are refused; a loop too slow for the
 * controller is no error (available false: only OPEN_LOOP flies). */
QzStatus qz_flight_init(QzFlight *f, const QzVehicleSettings *s);

/* saturation: QzMotorCommand.saturation of the previous tick (the rate PID's anti-windup). */
void qz_flight_update(QzFlight *f, const QzVehicleSettings *s, const QzSetpoint *sp, const QzImuSample *imu,
                      const QzEstimate *est, const QzDecision *dec, uint8_t saturation, QzControlOutput *out);

#endif
