/*
 * The tick's first stage: the sensor front end. ADC counts -> calibrated body rates and specific
 * force (qz_gyro, for the gyros and the accelerometers alike), rotated from the sensor board into
 * the airframe when the board is not level (docs/calibration.md, "Board level").
 */
#ifndef QZ_IMU_H
#define QZ_IMU_H

#include <stdbool.h>
#include "qz_stages.h"

/* The board-to-airframe rotation, derived once from QzVehicleSettings.level_rad. */
typedef struct {
    bool on;                      /* level_rad is not zero (a level board, the default, costs one test) */
    QzMat3 rot;                   /* v_airframe = rot v_board */
} QzImuLevel;

void qz_imu_update(const QzGyroSettings *gyro, const QzGyroSettings *acc, const QzImuLevel *level,
                   const QzVehicleInputs *in, QzImuSample *out);

#endif
