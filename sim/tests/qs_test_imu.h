/* IMU parameters for the sim's sensor tests (test_imu.c, test_imu_bandwidth.c). */
#ifndef QS_TEST_IMU_H
#define QS_TEST_IMU_H

#include <stdbool.h>
#include <string.h>

#include "qzsim/qs_imu.h"

/* Defaults with noise and random walk off (and, if ideal, every other error term too: unit scale,
 * no bias, no temperature drift, no misalignment), sampled at rate_hz. */
static inline QsImuParams qs_test_imu_params(bool ideal, double rate_hz)
{
    QsImuParams p;
    qs_imu_default_params(&p);
    QsSensorParams *sensors[2] = {&p.gyro, &p.acc};
    for (int k = 0; k < 2; k++) {
        QsSensorParams *s = sensors[k];
        for (int i = 0; i < 3; i++) {
            s->noise_density[i] = s->bias_rw_density[i] = 0.0;
            if (ideal) {
                s->scale[i] = 1.0;
                s->bias[i] = s->temp_coeff[i] = 0.0;
            }
        }
        if (ideal) {
            memset(s->misalignment, 0, sizeof s->misalignment);
        }
    }
    p.sample_rate_hz = rate_hz;
    return p;
}

#endif
