/*
 * The motor stage, and the safety gate: collective and torque -> qz_mixer -> per-motor throttle
 * (OPEN_LOOP: the mixer's thrust fraction as the paper's throttle; closed loop: the thrust model,
 * then sag compensation), and which ESCs may run. Armed, all of them; in the supervisor's motor
 * test only the tested one, at the supervisor's capped throttle; otherwise none: the ESCs get the
 * stop pulse whatever was computed.
 */
#ifndef QZ_MOTORS_H
#define QZ_MOTORS_H

#include <stdint.h>
#include "qz_stages.h"

typedef struct {
    QzMixer mixer;
    QzEscTiming esc;              /* the ESC frame at the loop rate, checked once at init */
} QzMotors;

/* QZ_ERR_ARG (m untouched) when the mixer's or the ESCs' settings are refused at this loop rate
 * and timer. */
QzStatus qz_motors_init(QzMotors *m, const QzVehicleSettings *s);

/* battery_v: the measured pack voltage (closed-loop modes scale the throttles by
 * QzVehicleSettings.battery_ref_v / battery_v; not finite or <= 0: unknown, no change). */
void qz_motors_update(const QzMotors *m, const QzVehicleSettings *s, const QzDecision *dec,
                      const QzControlOutput *ctl, float battery_v, QzMotorCommand *out);

#endif
