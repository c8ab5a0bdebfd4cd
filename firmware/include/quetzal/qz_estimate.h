/*
 * The attitude stage: Quetzal's estimator (qz_ahrs, the default) or the paper's gyro-only RK4
 * (qz_paper_attitude), fed at the fixed IMU period. With a divider above 1 the estimator updates
 * every that many ticks on the mean of their good samples, which is also its anti-alias filter.
 */
#ifndef QZ_ESTIMATE_H
#define QZ_ESTIMATE_H

#include <stdbool.h>
#include <stdint.h>
#include "qz_stages.h"

typedef struct {
    QzPaperAttitude attitude;     /* the paper's integrator */
    QzAhrs ahrs;                  /* Quetzal's estimator */
    uint8_t phase;                /* ticks since the last estimator update */
    QzVec3 gyro_sum, acc_sum;     /* good samples since the last estimator update ... */
    uint8_t gyro_n, acc_n;        /* ... and how many */
    uint64_t last_time_us;        /* the last sample used */
    bool has_time;
} QzEstimatorState;

/* QZ_ERR_ARG (e untouched) when the estimator's or the integrator's settings are refused. */
QzStatus qz_estimate_init(QzEstimatorState *e, const QzVehicleSettings *s);

/* One sample. armed: the supervisor's decision of the previous tick (an armed vehicle is never at
 * rest, however still it hovers, so its swing is not learned as gyro bias). */
void qz_estimate_update(QzEstimatorState *e, const QzVehicleSettings *s, const QzImuSample *imu, bool armed,
                        QzEstimate *out);

#endif
