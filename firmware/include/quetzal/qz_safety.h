/*
 * The safety stage: the facts the supervisor (qz_supervisor.h) judges by, gathered from the
 * sample, the estimate and the ground, the arm input's edges as requests, and its decision: whether
 * the motors may run, a motor test, a failsafe. Also watches for a stuck gyro (counts frozen on
 * every axis for QZ_GYRO_STUCK_MS and QZ_GYRO_STUCK_SAMPLES).
 */
#ifndef QZ_SAFETY_H
#define QZ_SAFETY_H

#include <stdbool.h>
#include <stdint.h>
#include "qz_stages.h"

typedef struct {
    QzSupervisor supervisor;
    bool arm_input;               /* the arm input of the last tick (edges are requests) */
    bool rest_calibrated;         /* the estimator has estimated the bias at rest since boot */
    uint16_t last_gyro_counts[3];
    float gyro_same_s;            /* how long the gyro counts have not changed, s */
    uint16_t gyro_same_n;         /* ... and for how many samples (saturating) */
} QzSafety;

/* QZ_ERR_ARG (s untouched) when the supervisor's settings are refused. Starts disarmed. */
QzStatus qz_safety_init(QzSafety *s, const QzSupervisorSettings *settings);

void qz_safety_update(QzSafety *s, const QzVehicleSettings *vs, const QzVehicleInputs *in, const QzImuSample *imu,
                      const QzEstimate *est, const QzSetpoint *sp, QzDecision *out);

#endif
