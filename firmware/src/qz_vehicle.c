/* One vehicle tick: IMU -> attitude -> open loop or qz_control -> mixer -> ESC (see qz_vehicle.h). */
#include "quetzal/qz_vehicle.h"
#include "qz_vehicle_priv.h"

#include <math.h>

/* The paper's gyro-only integrator over the time since the previous sample. */
static QzStatus update_paper(QzVehicle *v, const QzVehicleInputs *in, QzVec3 rate, uint32_t *flags)
{
    if (!v->has_time) {
        return QZ_OK;
    }
    float dt = qz_us_to_s(in->time_us - v->last_time_us);
    QzStatus status = qz_paper_attitude_update(&v->attitude, rate, dt);
    if (status == QZ_ERR_TIME) {
        *flags |= QZ_VEHICLE_TIME_REJECTED;
    }
    return status;
}

/* Adds a good sample to the window's sum; a saturated one is left out: a railed gyro or
 * accelerometer says nothing true. */
static void accumulate(QzVec3 *sum, uint8_t *n, const QzGyroSample *sample)
{
    if (sample->saturated == 0) {
        *sum = qz_vec3_add(*sum, sample->rate);
        (*n)++;
    }
}

/* The window's mean, or NaN (which the estimator rejects and reports) when no sample was good.
 * The mean rate over the window integrates the window's rotation to first order, and it is the
 * decimation's anti-alias filter. */
static QzVec3 window_mean(QzVec3 *sum, uint8_t *n)
{
    QzVec3 mean = *n == 0u ? (QzVec3){NAN, NAN, NAN} : qz_vec3_scale(*sum, 1.0f / (float)*n);
    *sum = (QzVec3){0.0f, 0.0f, 0.0f};
    *n = 0u;
    return mean;
}

/* Quetzal's estimator: one fixed-period update every ahrs_divider ticks, on the mean of their
 * samples (with a divider of 1, each sample itself). */
static void update_ahrs(QzVehicle *v, const QzVehicleOutputs *out, uint32_t *flags)
{
    QzVec3 gyr, acc;
    if (v->settings.ahrs_divider == 1u) { /* the window is the sample: no sums to pay for */
        gyr = out->gyro.saturated != 0 ? (QzVec3){NAN, NAN, NAN} : out->gyro.rate;
        acc = out->acc.saturated != 0 ? (QzVec3){NAN, NAN, NAN} : out->acc.rate;
    } else {
        accumulate(&v->gyro_sum, &v->gyro_n, &out->gyro);
        accumulate(&v->acc_sum, &v->acc_n, &out->acc);
        if (++v->ahrs_phase < v->settings.ahrs_divider) {
            return;
        }
        v->ahrs_phase = 0u;
        gyr = window_mean(&v->gyro_sum, &v->gyro_n);
        acc = window_mean(&v->acc_sum, &v->acc_n);
    }
    /* Armed, the vehicle is never at rest, however still it hovers: a slow swing on a tether or
     * the stand must not be learned as gyro bias (it was, all the time, in the tethered hover). */
    if (v->armed) {
        qz_ahrs_hold_rest(&v->ahrs);
    }
    qz_ahrs_update(&v->ahrs, gyr, acc);
    if (v->ahrs.flags != 0) {
        *flags |= QZ_VEHICLE_SAMPLE_REJECTED;
    }
}

static void report_attitude(const QzVehicle *v, QzVehicleOutputs *out, uint32_t *flags)
{
    if (v->settings.estimator == QZ_ESTIMATOR_PAPER) {
        out->q = qz_paper_attitude_quat(&v->attitude);
        out->gyro_bias = (QzVec3){0.0f, 0.0f, 0.0f};
        out->at_rest = false;
        out->attitude_converged = true;
        if (v->attitude.singular) {
            *flags |= QZ_VEHICLE_ATTITUDE_SINGULAR;
        }
    } else {
        out->q = qz_ahrs_quat(&v->ahrs);
        out->gyro_bias = v->ahrs.bias;
        out->at_rest = qz_ahrs_at_rest(&v->ahrs);
        out->attitude_converged = qz_ahrs_converged(&v->ahrs);
    }
}

/* The mode this tick flies: closed-loop modes need the controller and a converged estimate. */
static uint8_t flight_mode(const QzVehicle *v, uint8_t requested, const QzVehicleOutputs *out, uint32_t *flags)
{
    if (requested == QZ_FLIGHT_OPEN_LOOP) {
        return QZ_FLIGHT_OPEN_LOOP;
    }
    if ((requested == QZ_FLIGHT_STABILIZED || requested == QZ_FLIGHT_RATE) && v->control_available &&
        out->attitude_converged) {
        return requested;
    }
    *flags |= QZ_VEHICLE_MODE_REFUSED;
    return QZ_FLIGHT_OPEN_LOOP;
}

/* A rotor's speed is about Kv * V * throttle, so its thrust for a throttle falls with the square of
 * a sagging pack's voltage; scaling the throttles by V_ref / V keeps it (at most +50 %, so a bad
 * voltage reading cannot run the motors away; an unknown or low-confidence reading changes nothing). */
static void compensate_sag(const QzVehicle *v, float battery_v, float throttle[QZ_MOTOR_COUNT])
{
    const float ref = v->settings.battery_ref_v;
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

/* Collective and torque -> mixer -> per-motor throttle. OPEN_LOOP is the paper's stand test (one
 * speed command, no torque, thrust ~ throttle^2); the closed-loop modes run qz_control, whose
 * thrust model maps the same throttle to the same collective when its factor is 1. */
static void fly(QzVehicle *v, const QzVehicleInputs *in, float throttle, QzVehicleOutputs *out, uint32_t *flags)
{
    const QzControlSettings *cs = &v->settings.control;
    const float full = (float)QZ_MOTOR_COUNT * v->settings.mixer.max_thrust_n;
    out->mode = v->armed ? flight_mode(v, in->mode, out, flags) : QZ_FLIGHT_OPEN_LOOP;
    out->rate_sp = (QzVec3){0.0f, 0.0f, 0.0f};
    out->torque_nm = (QzVec3){0.0f, 0.0f, 0.0f};
    float collective = 0.0f;
    if (!v->armed || out->mode == QZ_FLIGHT_OPEN_LOOP) {
        /* A switch to a closed-loop mode starts from rest, with a controller update at once. */
        qz_control_reset(&v->control);
        v->control_phase = 0u;
        if (!v->armed) {
            v->mixer_saturation = 0u;
        } else {
            collective = throttle * throttle * full;
        }
    } else {
        if (v->control_phase == 0u) {
            QzVec3 rate = qz_vec3_sub(out->gyro.rate, out->gyro_bias);
            v->held_rate_sp = out->mode == QZ_FLIGHT_STABILIZED
                                  ? qz_control_stabilized(&v->control, out->q, in->stick[0], in->stick[1],
                                                          in->stick[2])
                                  : qz_control_rate_setpoint(cs, in->stick[0], in->stick[1], in->stick[2]);
            QzRateOutput ro;
            qz_control_rate(&v->control, v->held_rate_sp, rate, v->mixer_saturation, &ro);
            v->held_torque_nm = ro.torque_nm;
        }
        /* Between controller updates the mixer keeps its torque, and takes the new throttle. */
        v->control_phase = (uint8_t)(v->control_phase + 1u >= v->settings.control_divider ? 0u
                                                                                           : v->control_phase + 1u);
        out->rate_sp = v->held_rate_sp;
        out->torque_nm = v->held_torque_nm;
        collective = qz_thrust_for_throttle(throttle, cs->thrust_model_factor) * full;
    }
    qz_mixer_mix(&v->mixer, collective, out->torque_nm, &out->mix);
    if (out->mix.flags != 0) {
        *flags |= QZ_VEHICLE_MIXER_LIMITED;
    }
    v->mixer_saturation = qz_control_saturation(out->mix.flags);
    if (!v->armed) {
        for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
            out->motor_throttle[i] = 0.0f;
        }
    } else if (out->mode == QZ_FLIGHT_OPEN_LOOP) {
        for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
            out->motor_throttle[i] = qz_throttle_from_fraction(out->mix.fraction[i]);
        }
    } else {
        qz_control_motor_throttle(&out->mix, cs->thrust_model_factor, out->motor_throttle);
        compensate_sag(v, in->battery_v, out->motor_throttle);
    }
}

QzStatus qz_step(QzVehicle *v, const QzVehicleInputs *in, QzVehicleOutputs *out)
{
    uint32_t flags = 0;
    QzStatus status = QZ_OK;

    out->gyro = qz_gyro_convert(&v->settings.gyro, in->gyro_counts);
    out->acc = qz_gyro_convert(&v->settings.acc, in->acc_counts);
    if (v->level_on) { /* a level board (the default) costs one test */
        out->gyro.rate = qz_mat3_mul_vec3(v->level_rot, out->gyro.rate);
        out->acc.rate = qz_mat3_mul_vec3(v->level_rot, out->acc.rate);
    }
    if (out->gyro.saturated != 0) {
        flags |= QZ_VEHICLE_GYRO_SATURATED;
    }
    if (out->acc.saturated != 0) {
        flags |= QZ_VEHICLE_ACC_SATURATED;
    }

    /* A sample whose time did not advance is not used (the first one only sets the clock). */
    if (v->has_time && in->time_us <= v->last_time_us) {
        flags |= QZ_VEHICLE_TIME_REJECTED;
        status = QZ_ERR_TIME;
    } else {
        if (v->settings.estimator == QZ_ESTIMATOR_PAPER) {
            status = update_paper(v, in, out->gyro.rate, &flags);
        } else {
            /* The estimator runs at the fixed IMU period; a gap of more than two periods means
             * lost samples: reported, and the new sample is still used. */
            if (v->has_time &&
                qz_us_to_s(in->time_us - v->last_time_us) * v->settings.imu_rate_hz > 2.0f) {
                flags |= QZ_VEHICLE_TIME_REJECTED;
                status = QZ_ERR_TIME;
            }
            update_ahrs(v, out, &flags);
        }
        v->last_time_us = in->time_us;
        v->has_time = true;
    }
    report_attitude(v, out, &flags);

    float throttle = in->throttle;
    if (!isfinite(throttle)) {
        flags |= QZ_VEHICLE_THROTTLE_INVALID;
        throttle = 0.0f;
    }
    /* Finite here, so plain compares clamp as fmaxf and fminf would, without two calls. */
    throttle = throttle > 0.0f ? throttle : 0.0f;
    throttle = throttle < 1.0f ? throttle : 1.0f;
    qz_vehicle_supervise(v, in, throttle, out, &flags);
    fly(v, in, throttle, out, &flags);
    qz_esc_output_at(&v->settings.esc, v->armed, out->motor_throttle, v->settings.imu_rate_hz,
                     v->settings.timer_clock_hz, v->settings.timer_max_counts, &out->esc);
    qz_vehicle_apply_motor_test(v, out);
    out->armed = v->armed;
    out->flags = flags;
    return status;
}

QzStatus qz_vehicle_motor_test(const QzVehicle *v, int motor, float throttle, QzVehicleOutputs *out)
{
    if (v->armed || out->armed || motor < 0 || motor >= QZ_MOTOR_COUNT || !isfinite(throttle)) {
        return QZ_ERR_ARG;
    }
    float t[QZ_MOTOR_COUNT] = {0.0f, 0.0f, 0.0f, 0.0f};
    t[motor] = throttle > 0.0f ? (throttle < 1.0f ? throttle : 1.0f) : 0.0f;
    QzEscOutput driven;
    const QzVehicleSettings *s = &v->settings;
    if (qz_esc_output_at(&s->esc, true, t, s->imu_rate_hz, s->timer_clock_hz, s->timer_max_counts,
                         &driven) != QZ_OK) {
        return QZ_ERR_ARG;
    }
    /* Only the tested motor takes the armed pulse; the others keep qz_step's stop pulse. */
    out->esc.duty_pct[motor] = driven.duty_pct[motor];
    out->esc.pulse_us[motor] = driven.pulse_us[motor];
    out->esc.compare[motor] = driven.compare[motor];
    out->motor_throttle[motor] = t[motor];
    return QZ_OK;
}
