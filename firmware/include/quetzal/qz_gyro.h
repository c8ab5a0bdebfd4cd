/*
 * The rate-gyro front end (§IV): ADC counts -> sensor reading -> calibrated rate.
 *
 * counts -> volts:    v = counts * adc_vref_v / adc_full_scale
 * volts -> reading:   reading = (v - zero_rate_v) / sensitivity_v_per_unit
 *                     (the sensor's nominal unit; the paper's readings are in deg/s)
 * reading -> rate:    omega = cal_matrix * (reading - cal_bias)   [rad/s, body axes]
 *
 * The paper's per-axis model rate = (reading - b) / m (1.13)-(1.15), fitted
 * against a reference rate in deg/s, is the diagonal case
 * cal_matrix = diag((pi/180) / m);
 * the full error model (scale, misalignment, cross-axis) fills the whole
 * matrix without a change here. Samples within rail_margin_counts of 0 or of
 * full scale are flagged as saturated: the true rate may be beyond the range.
 */
#ifndef QZ_GYRO_H
#define QZ_GYRO_H

#include <stdint.h>
#include "qz_math.h"
#include "qz_status.h"

/* The range of each setting, declared once: qz_gyro_check_settings checks against these, and the
 * parameter table (qz_params.c) offers the same bounds to the ground station (CAL_GYRO_*, and
 * CAL_ACC_* for the accelerometer, which has the same front end). Each cal_matrix entry is within
 * +-QZ_GYRO_CAL_MATRIX_MAX, each cal_bias within +-QZ_GYRO_CAL_BIAS_MAX, and each sensitivity's
 * magnitude within [QZ_GYRO_SENSITIVITY_MIN, QZ_GYRO_SENSITIVITY_MAX], of either sign (a sensor
 * whose output falls with the rate; the calibration lab fits such chains). */
#define QZ_GYRO_FULL_SCALE_MIN 3          /* counts: a rail each side and one count between */
#define QZ_GYRO_FULL_SCALE_MAX 65535      /* counts: the field's type */
#define QZ_GYRO_VREF_MIN_V 0.5f
#define QZ_GYRO_VREF_MAX_V 50.0f
#define QZ_GYRO_ZERO_RATE_MAX_V 10.0f     /* from 0 V */
#define QZ_GYRO_SENSITIVITY_MIN 1e-6f     /* V per reading unit */
#define QZ_GYRO_SENSITIVITY_MAX 1.0f
#define QZ_GYRO_READING_UNIT_MIN 1e-6f    /* SI units per reading unit */
#define QZ_GYRO_READING_UNIT_MAX 100.0f
#define QZ_GYRO_CAL_BIAS_MAX 1000.0f      /* reading units */
#define QZ_GYRO_CAL_MATRIX_MAX 10.0f      /* SI units per reading unit */

typedef struct {
    uint16_t adc_full_scale;          /* counts at adc_vref_v; 1023 for a 10-bit ADC */
    float adc_vref_v;                 /* ADC reference voltage, V */
    float zero_rate_v[3];             /* sensor output at zero rate, V, per axis */
    float sensitivity_v_per_unit[3];  /* sensor output per reading unit, V/unit, per axis */
    float reading_unit_rad_s;         /* one reading unit in rad/s (pi/180 for deg/s) */
    float cal_bias[3];                /* calibration bias b, reading units */
    float cal_matrix[3][3];           /* calibration matrix, rad/s per reading unit */
    uint16_t rail_margin_counts;      /* saturation band at each rail, counts */
} QzGyroSettings;

typedef struct {
    QzVec3 reading;        /* sensor reading, reading units */
    QzVec3 rate;           /* calibrated body rate, rad/s */
    uint8_t saturated;     /* bit i set: axis i at an ADC rail */
} QzGyroSample;

/*
 * Defaults for the paper's IMU, an IDG-500/ISZ-500-class analog gyro pair
 * (assumed, the paper does not name them): 10-bit ADC at 3.3 V, zero rate at
 * 1.35 V, 2 mV per deg/s, readings in deg/s, identity calibration.
 */
QzGyroSettings qz_gyro_default_settings(void);

/*
 * The same analog chain serves the accelerometers, with readings in m/s^2 of specific force
 * (reading_unit_rad_s then means "SI units per reading unit": 1). Defaults for an
 * ADXL335-class part on the same 10-bit ADC: 1.65 V at 0, 300 mV per g (0.0306 V per m/s^2,
 * +-54 m/s^2 of range, 0.105 m/s^2 per count), identity calibration.
 */
QzGyroSettings qz_acc_default_settings(void);

/* QZ_ERR_ARG when a setting is not finite or outside its QZ_GYRO_* range above, or the rail
 * margins leave no count between them. */
QzStatus qz_gyro_check_settings(const QzGyroSettings *settings);

/*
 * Sets the paper's per-axis calibration from the fit reading = m * rate + b
 * (rate in deg/s, m in reading units per deg/s, b in reading units):
 * cal_bias = b, cal_matrix = diag((pi/180) / m). QZ_ERR_ARG (nothing
 * changed) when an m is zero or a value is not finite.
 */
QzStatus qz_gyro_set_axis_calibration(QzGyroSettings *settings, const float m[3], const float b[3]);

/* Converts one sample of three ADC readings (counts above full scale are clamped and flagged). */
QzGyroSample qz_gyro_convert(const QzGyroSettings *settings, const uint16_t counts[3]);
/* The same into *out: the tick's front end fills its sample in place, without the copy of a
 * returned struct. */
void qz_gyro_convert_into(const QzGyroSettings *settings, const uint16_t counts[3], QzGyroSample *out);

#endif
