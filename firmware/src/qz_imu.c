/* The sensor front end (qz_imu.h). */
#include "quetzal/qz_imu.h"

void qz_imu_update(const QzGyroSettings *gyro, const QzGyroSettings *acc, const QzImuLevel *level,
                   const QzVehicleInputs *in, QzImuSample *out)
{
    out->time_us = in->time_us;
    qz_gyro_convert_into(gyro, in->gyro_counts, &out->gyro);
    qz_gyro_convert_into(acc, in->acc_counts, &out->acc);
    if (level->on) {
        out->gyro.rate = qz_mat3_mul_vec3(level->rot, out->gyro.rate);
        out->acc.rate = qz_mat3_mul_vec3(level->rot, out->acc.rate);
    }
    out->flags = (out->gyro.saturated != 0 ? (uint32_t)QZ_VEHICLE_GYRO_SATURATED : 0u) |
                 (out->acc.saturated != 0 ? (uint32_t)QZ_VEHICLE_ACC_SATURATED : 0u);
}
