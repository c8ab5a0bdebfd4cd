/* The attitude stage (qz_estimate.h). */
#include "quetzal/qz_estimate.h"

#include <math.h>

QzStatus qz_estimate_init(QzEstimatorState *e, const QzVehicleSettings *s)
{
    QzPaperAttitude attitude;
    QzAhrs ahrs;
    QzEuler level = {0.0f, 0.0f, 0.0f};
    if (qz_ahrs_init(&ahrs, &s->ahrs, (float)s->ahrs_divider / s->imu_rate_hz) != QZ_OK ||
        qz_paper_attitude_init(&attitude, &s->attitude, level) != QZ_OK) {
        return QZ_ERR_ARG;
    }
    e->attitude = attitude;
    e->ahrs = ahrs;
    e->phase = 0u;
    e->gyro_sum = e->acc_sum = (QzVec3){0.0f, 0.0f, 0.0f};
    e->gyro_n = e->acc_n = 0u;
    e->last_time_us = 0u;
    e->has_time = false;
    return QZ_OK;
}

/* The paper's gyro-only integrator over the time since the previous sample. */
static QzStatus update_paper(QzEstimatorState *e, const QzImuSample *imu, uint32_t *flags)
{
    if (!e->has_time) {
        return QZ_OK;
    }
    float dt = qz_us_to_s(imu->time_us - e->last_time_us);
    QzStatus status = qz_paper_attitude_update(&e->attitude, imu->gyro.rate, dt);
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
static void update_ahrs(QzEstimatorState *e, const QzVehicleSettings *s, const QzImuSample *imu, bool armed,
                        uint32_t *flags)
{
    QzVec3 gyr, acc;
    if (s->ahrs_divider == 1u) { /* the window is the sample: no sums to pay for */
        gyr = imu->gyro.saturated != 0 ? (QzVec3){NAN, NAN, NAN} : imu->gyro.rate;
        acc = imu->acc.saturated != 0 ? (QzVec3){NAN, NAN, NAN} : imu->acc.rate;
    } else {
        accumulate(&e->gyro_sum, &e->gyro_n, &imu->gyro);
        accumulate(&e->acc_sum, &e->acc_n, &imu->acc);
        if (++e->phase < s->ahrs_divider) {
            return;
        }
        e->phase = 0u;
        gyr = window_mean(&e->gyro_sum, &e->gyro_n);
        acc = window_mean(&e->acc_sum, &e->acc_n);
    }
    /* Armed, the vehicle is never at rest, however still it hovers: a slow swing on a tether or
     * the stand must not be learned as gyro bias (it was, all the time, in the tethered hover). */
    if (armed) {
        qz_ahrs_hold_rest(&e->ahrs);
    }
    qz_ahrs_update(&e->ahrs, gyr, acc);
    if (e->ahrs.flags != 0) {
        *flags |= QZ_VEHICLE_SAMPLE_REJECTED;
    }
}

void qz_estimate_update(QzEstimatorState *e, const QzVehicleSettings *s, const QzImuSample *imu, bool armed,
                        QzEstimate *out)
{
    uint32_t flags = 0;
    QzStatus status = QZ_OK;
    /* A sample whose time did not advance is not used (the first one only sets the clock). */
    if (e->has_time && imu->time_us <= e->last_time_us) {
        flags |= QZ_VEHICLE_TIME_REJECTED;
        status = QZ_ERR_TIME;
    } else {
        if (s->estimator == QZ_ESTIMATOR_PAPER) {
            status = update_paper(e, imu, &flags);
        } else {
            /* The estimator runs at the fixed IMU period; a gap of more than two periods means
             * lost samples: reported, and the new sample is still used. */
            if (e->has_time && qz_us_to_s(imu->time_us - e->last_time_us) * s->imu_rate_hz > 2.0f) {
                flags |= QZ_VEHICLE_TIME_REJECTED;
                status = QZ_ERR_TIME;
            }
            update_ahrs(e, s, imu, armed, &flags);
        }
        e->last_time_us = imu->time_us;
        e->has_time = true;
    }
    if (s->estimator == QZ_ESTIMATOR_PAPER) {
        out->q = qz_paper_attitude_quat(&e->attitude);
        out->gyro_bias = (QzVec3){0.0f, 0.0f, 0.0f};
        out->at_rest = false;
        out->converged = true;
        if (e->attitude.singular) {
            flags |= QZ_VEHICLE_ATTITUDE_SINGULAR;
        }
    } else {
        out->q = qz_ahrs_quat(&e->ahrs);
        out->gyro_bias = e->ahrs.bias;
        out->at_rest = qz_ahrs_at_rest(&e->ahrs);
        out->converged = qz_ahrs_converged(&e->ahrs);
    }
    out->status = status;
    out->flags = flags;
}
