/* The motor stage and the safety gate (qz_motors.h). */
#include "quetzal/qz_motors.h"

#include <math.h>

QzStatus qz_motors_init(QzMotors *m, const QzVehicleSettings *s)
{
    QzMixer mixer;
    QzEscTiming esc;
    if (qz_mixer_init(&mixer, &s->mixer) != QZ_OK ||
        qz_esc_timing(&s->esc, s->imu_rate_hz, s->timer_clock_hz, s->timer_max_counts, &esc) != QZ_OK) {
        return QZ_ERR_ARG;
    }
    m->mixer = mixer;
    m->esc = esc;
    return QZ_OK;
}

/* A rotor's speed is about Kv * V * throttle, so its thrust for a throttle falls with the square of
 * a sagging pack's voltage; scaling the throttles by V_ref / V keeps it (at most +50 %, so a bad
 * voltage reading cannot run the motors away; an unknown or low-confidence reading changes nothing). */
static void compensate_sag(float ref, float battery_v, float throttle[QZ_MOTOR_COUNT])
{
    if (!(ref > 0.0f) || !(battery_v > 0.5f * ref) || !(battery_v < ref)) {
        return;
    }
    float k = ref / battery_v;
    k = k < 1.5f ? k : 1.5f;
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        float t = throttle[i] * k;
        throttle[i] = t < 1.0f ? t : 1.0f;
    }
}

void qz_motors_update(const QzMotors *m, const QzVehicleSettings *s, const QzDecision *dec,
                      const QzControlOutput *ctl, float battery_v, QzMotorCommand *out)
{
    qz_mixer_mix(&m->mixer, ctl->collective_n, ctl->torque_nm, &out->mix);
    out->flags = out->mix.flags != 0 ? (uint32_t)QZ_VEHICLE_MIXER_LIMITED : 0u;
    out->saturation = qz_control_saturation(out->mix.flags);
    if (!dec->armed) {
        for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
            out->throttle[i] = 0.0f;
        }
    } else if (ctl->mode == QZ_FLIGHT_OPEN_LOOP) {
        for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
            out->throttle[i] = qz_throttle_from_fraction(out->mix.fraction[i]);
        }
    } else {
        qz_control_motor_throttle(&out->mix, s->control.thrust_model_factor, out->throttle);
        compensate_sag(s->battery_ref_v, battery_v, out->throttle);
    }
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        out->run[i] = dec->armed;
    }
    /* The bench test drives one motor of a disarmed vehicle, at the throttle the supervisor capped. */
    const QzSupervisorOutputs *sup = &dec->supervisor;
    if (sup->state == QZ_SUP_MOTOR_TEST && sup->motor_test_motor >= 0 && sup->motor_test_motor < QZ_MOTOR_COUNT &&
        isfinite(sup->motor_test_throttle)) {
        float t = sup->motor_test_throttle;
        out->throttle[sup->motor_test_motor] = t > 0.0f ? (t < 1.0f ? t : 1.0f) : 0.0f;
        out->run[sup->motor_test_motor] = true;
    }
}
