/* Vehicle-test helpers shared by test_vehicle*.c: ADC counts of the default sensors, a still level
 * sample, the default vehicle at the paper's 10 Hz. */
#ifndef QZ_VEHICLE_TEST_H
#define QZ_VEHICLE_TEST_H

#include <math.h>
#include <string.h>

#include "qz_test.h"
#include "quetzal/qz_vehicle.h"

/* Counts of the default gyro for a rate in deg/s (identity calibration), as an ADC rounds. */
static inline uint16_t counts(float rate_dps)
{
    return (uint16_t)lroundf((1.35f + 0.002f * rate_dps) / 3.3f * 1023.0f);
}

/* Counts of the default accelerometer for a specific force in m/s^2 (1.65 V at 0, 0.3 V per g). */
static inline uint16_t acc_counts(float f_mps2)
{
    return (uint16_t)lroundf((1.65f + 0.3f / 9.80665f * f_mps2) / 3.3f * 1023.0f);
}

/* Level and still: FRD body, the specific force points up (-z). */
static inline QzVehicleInputs at_rest(uint64_t t_us)
{
    QzVehicleInputs in;
    memset(&in, 0, sizeof in);
    in.time_us = t_us;
    for (int i = 0; i < 3; i++) {
        in.gyro_counts[i] = counts(0.0f);
        in.acc_counts[i] = acc_counts(i == 2 ? -9.80665f : 0.0f);
    }
    in.mode = QZ_FLIGHT_OPEN_LOOP;
    in.link_ok = true;       /* the ground station is there */
    in.battery_v = NAN;      /* not measured */
    return in;
}

/* The default vehicle at the paper's 100 ms acquisition period, for tests that step it (the default
 * loop is 1 kHz). */
static inline QzVehicleSettings paper_rate(void)
{
    QzVehicleSettings s = qz_vehicle_default_settings();
    s.imu_rate_hz = 10.0f;
    return s;
}

#endif
