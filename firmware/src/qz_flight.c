/* The flight controller stage (qz_flight.h). */
#include "quetzal/qz_flight.h"

QzStatus qz_flight_init(QzFlight *f, const QzVehicleSettings *s)
{
    QzControl control;
    if (qz_control_check_settings(&s->control) != QZ_OK) {
        return QZ_ERR_ARG;
    }
    /* The controller's filters need their update rate well above their cut-off: at the paper's
     * 10 Hz only OPEN_LOOP flies, and a closed-loop mode request is refused (reported each tick). */
    f->available = qz_control_init(&control, &s->control, (float)s->control_divider / s->imu_rate_hz) == QZ_OK;
    f->control = control;
    f->phase = 0u;
    f->held_rate_sp = f->held_torque_nm = (QzVec3){0.0f, 0.0f, 0.0f};
    return QZ_OK;
}

/* The mode this tick flies: closed-loop modes need the controller and a converged estimate. */
static uint8_t mode_flown(const QzFlight *f, const QzSetpoint *sp, const QzEstimate *est, uint32_t *flags)
{
    if (sp->mode == QZ_FLIGHT_OPEN_LOOP) {
        return QZ_FLIGHT_OPEN_LOOP;
    }
    if ((sp->mode == QZ_FLIGHT_STABILIZED || sp->mode == QZ_FLIGHT_RATE) && f->available && est->converged) {
        return sp->mode;
    }
    *flags |= QZ_VEHICLE_MODE_REFUSED;
    return QZ_FLIGHT_OPEN_LOOP;
}

void qz_flight_update(QzFlight *f, const QzVehicleSettings *s, const QzSetpoint *sp, const QzImuSample *imu,
                      const QzEstimate *est, const QzDecision *dec, uint8_t saturation, QzControlOutput *out)
{
    const QzControlSettings *cs = &s->control;
    const float full = (float)QZ_MOTOR_COUNT * s->mixer.max_thrust_n;
    out->flags = 0;
    out->mode = dec->armed ? mode_flown(f, sp, est, &out->flags) : QZ_FLIGHT_OPEN_LOOP;
    out->rate_sp = (QzVec3){0.0f, 0.0f, 0.0f};
    out->torque_nm = (QzVec3){0.0f, 0.0f, 0.0f};
    out->collective_n = 0.0f;
    if (!dec->armed || out->mode == QZ_FLIGHT_OPEN_LOOP) {
        /* A switch to a closed-loop mode starts from rest, with a controller update at once. */
        qz_control_reset(&f->control);
        f->phase = 0u;
        if (dec->armed) {
            out->collective_n = sp->throttle * sp->throttle * full;
        }
        return;
    }
    if (f->phase == 0u) {
        QzVec3 rate = qz_vec3_sub(imu->gyro.rate, est->gyro_bias);
        f->held_rate_sp = out->mode == QZ_FLIGHT_STABILIZED
                              ? qz_control_stabilized(&f->control, est->q, sp->stick[0], sp->stick[1], sp->stick[2])
                              : qz_control_rate_setpoint(cs, sp->stick[0], sp->stick[1], sp->stick[2]);
        QzRateOutput ro;
        qz_control_rate(&f->control, f->held_rate_sp, rate, saturation, &ro);
        f->held_torque_nm = ro.torque_nm;
    }
    /* Between controller updates the mixer keeps its torque, and takes the new throttle. */
    f->phase = (uint8_t)(f->phase + 1u >= s->control_divider ? 0u : f->phase + 1u);
    out->rate_sp = f->held_rate_sp;
    out->torque_nm = f->held_torque_nm;
    out->collective_n = qz_thrust_for_throttle(sp->throttle, cs->thrust_model_factor) * full;
}
