/*
 * The IMU as the paper's chain sees it (§IV): true quantity -> sensor error
 * model -> analog voltage -> ADC counts. One model for the rate gyros and one
 * for the accelerometers, each three axes. Host only, double precision, no heap;
 * randomness from a seeded generator in the model's state, so a run is
 * reproducible for a given seed.
 *
 * Per axis i, for a true input u (rad/s for gyros, specific force m/s^2 for accelerometers,
 * body axes), first low-passed if bandwidth_hz > 0 (a MEMS sensor's digital filter, below),
 *   reading = scale_i * (M u)_i + bias_i + b_rw_i(t) + temp_coeff_i * (T - 25 C)
 *             + white noise of density noise_density_i       [in the sensor's output unit]
 * where M = I + misalignment (off-diagonal cross-axis terms), the bias random walk b_rw
 * grows with density bias_rw_density_i, and the reading is in the unit the sensor's analog
 * sensitivity refers to (deg/s for the paper's gyros, m/s^2 for the accelerometers):
 *   volts = zero_v_i + sensitivity_v_i * reading,  counts = round(volts / vref * full_scale)
 * clamped to [0, full_scale] (saturation at the rails). Faults override an axis.
 *
 * The low-pass is one pole at bandwidth_hz, tau = 1/(2 pi f), on each axis of u, started at the
 * first sample's input. A MEMS sensor filters far faster than it is read, so the filter is the
 * continuous one: each sample is its exact output for an input linear between the samples,
 *   lp = a lp + (1 - a) u_prev + (u - u_prev) (1 - tau (1 - a) / dt),   a = exp(-dt / tau),
 * and its delay, 1/(2 pi f) at low frequencies (3.2 ms at 50 Hz), is the same at any sample rate.
 * bandwidth_hz = 0 leaves u untouched (bit for bit the sensor without the filter).
 */
#ifndef QS_IMU_H
#define QS_IMU_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef enum {
    QS_FAULT_NONE = 0,
    QS_FAULT_STUCK = 1,     /* the axis repeats its last counts */
    QS_FAULT_RAIL_HIGH = 2, /* the axis reads full scale */
    QS_FAULT_RAIL_LOW = 3,  /* the axis reads 0 */
    QS_FAULT_NAN = 4        /* the SI output is NaN (a digital sensor's garbage); counts read 0 */
} QsFault;

typedef struct {
    double unit_per_si;              /* reading units per SI unit: 180/pi for deg/s gyros, 1 for m/s^2 */
    double scale[3];                 /* 1 = ideal */
    double misalignment[3][3];       /* added to the identity; diagonal ignored */
    double bias[3];                  /* reading units */
    double noise_density[3];         /* reading units / sqrt(Hz) */
    double bias_rw_density[3];       /* reading units / sqrt(s) */
    double temp_coeff[3];            /* reading units per deg C, from 25 C */
    double zero_v[3];                /* V at zero reading */
    double sensitivity_v[3];         /* V per reading unit */
    double adc_vref_v;
    uint16_t adc_full_scale;         /* 1023 for 10 bits */
    double bandwidth_hz;             /* one-pole low-pass on u, Hz, below sample_rate_hz / 2; 0 = none */
} QsSensorParams;

typedef struct {
    QsSensorParams gyro;
    QsSensorParams acc;
    double imu_pos_body_m[3];        /* IMU position from the centre of mass, body axes */
    double temperature_c;            /* constant, or ramped by the runner */
    double sample_rate_hz;           /* the noise bandwidth: white noise std = density * sqrt(rate) */
} QsImuParams;

typedef struct {
    uint16_t gyro_counts[3];
    uint16_t acc_counts[3];
    double gyro_reading[3];          /* before the ADC, reading units */
    double acc_reading[3];
    double gyro_si[3];               /* the sensor's estimate in SI from the nominal chain: rad/s */
    double acc_si[3];                /* m/s^2; NaN under QS_FAULT_NAN */
} QsImuSample;

typedef struct {
    QsImuParams params;
    uint64_t rng[4];                 /* xoshiro256** state */
    double gyro_rw[3], acc_rw[3];    /* bias random-walk states, reading units */
    QsFault gyro_fault[3], acc_fault[3];
    QsImuSample last;
    bool has_last;
    double lp[2][3];                 /* the low-pass outputs, [0] gyro, [1] accelerometer, SI */
    double lp_in[2][3];              /* the inputs of the last sample, SI */
    bool lp_started;                 /* lp holds a sample (cleared by qs_imu_init) */
    /* Derived by qs_imu_init from params, [0] gyro, [1] accelerometer, so that a sample needs
     * no division or root. Re-run qs_imu_init after changing params; temperature_c alone is
     * read afresh at every sample (the runner ramps it). */
    double gain[2][3];               /* scale * unit_per_si */
    double noise_std[2][3];          /* noise_density * sqrt(sample_rate_hz), reading units */
    double si_per_v[2][3];           /* 1 / (sensitivity_v * unit_per_si) */
    double counts_per_v[2], v_per_count[2];
} QsImu;

/*
 * Defaults of docs/airframe.md: the paper's gyros (10-bit ADC at 3.3 V, 1.35 V at zero,
 * 2 mV per deg/s, with small errors of the size the paper's calibration found) and
 * ADXL335-class accelerometers (1.65 V at zero, 300 mV per g = 30.6 mV per m/s^2, on the same
 * ADC), sampled at 10 Hz.
 */
void qs_imu_default_params(QsImuParams *p);

/* Validates and seeds. Returns 0, or -1 with a one-line reason in err. */
int qs_imu_init(QsImu *imu, const QsImuParams *p, uint64_t seed, char *err, size_t err_len);

/* One sample for the true body rate (rad/s) and specific force at the IMU (m/s^2, body),
 * advancing the random walks and the low-pass by dt_s (the time since the previous sample;
 * 0 or not finite: neither moves). */
void qs_imu_sample(QsImu *imu, const double omega_body[3], const double specific_force_body[3],
                   double dt_s, QsImuSample *out);

/* Sets or clears a fault: sensor 0 = gyro, 1 = accelerometer; axis 0..2. */
void qs_imu_set_fault(QsImu *imu, int sensor, int axis, QsFault fault);

/* A standard normal deviate from the generator (Box-Muller or similar); exposed for tests. */
double qs_rng_normal(uint64_t state[4]);
/* Uniform in [0, 1). */
double qs_rng_uniform(uint64_t state[4]);

#endif
