/* Rate-gyro front end: ADC counts to calibrated body rates (see qz_gyro.h). */
#include "quetzal/qz_gyro.h"
#include "quetzal/qz_units.h"

#include <math.h>


QzGyroSettings qz_gyro_default_settings(void)
{
    QzGyroSettings s = {
        .adc_full_scale = 1023,
        .adc_vref_v = 3.3f,
        .zero_rate_v = {1.35f, 1.35f, 1.35f},
        .sensitivity_v_per_unit = {0.002f, 0.002f, 0.002f},
        .reading_unit_rad_s = QZ_RAD_PER_DEG,
        .cal_bias = {0.0f, 0.0f, 0.0f},
        .cal_matrix = {{QZ_RAD_PER_DEG, 0.0f, 0.0f}, {0.0f, QZ_RAD_PER_DEG, 0.0f}, {0.0f, 0.0f, QZ_RAD_PER_DEG}},
        .rail_margin_counts = 1,
    };
    return s;
}

QzGyroSettings qz_acc_default_settings(void)
{
    const float v_per_mps2 = 0.300f / QZ_G_MPS2;
    QzGyroSettings s = {
        .adc_full_scale = 1023,
        .adc_vref_v = 3.3f,
        .zero_rate_v = {1.65f, 1.65f, 1.65f},
        .sensitivity_v_per_unit = {v_per_mps2, v_per_mps2, v_per_mps2},
        .reading_unit_rad_s = 1.0f,
        .cal_bias = {0.0f, 0.0f, 0.0f},
        .cal_matrix = {{1.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, {0.0f, 0.0f, 1.0f}},
        .rail_margin_counts = 1,
    };
    return s;
}

static bool in_range(float x, float lo, float hi) { return x >= lo && x <= hi; } /* false for NaN */

QzStatus qz_gyro_check_settings(const QzGyroSettings *s)
{
    /* adc_full_scale's upper end, QZ_GYRO_FULL_SCALE_MAX, is its type's. */
    if (s->adc_full_scale < QZ_GYRO_FULL_SCALE_MIN || !in_range(s->adc_vref_v, QZ_GYRO_VREF_MIN_V, QZ_GYRO_VREF_MAX_V) ||
        !in_range(s->reading_unit_rad_s, QZ_GYRO_READING_UNIT_MIN, QZ_GYRO_READING_UNIT_MAX) ||
        2u * s->rail_margin_counts >= s->adc_full_scale) {
        return QZ_ERR_ARG;
    }
    for (int i = 0; i < 3; i++) {
        if (!in_range(s->zero_rate_v[i], 0.0f, QZ_GYRO_ZERO_RATE_MAX_V) ||
            !in_range(s->cal_bias[i], -QZ_GYRO_CAL_BIAS_MAX, QZ_GYRO_CAL_BIAS_MAX) ||
            !in_range(fabsf(s->sensitivity_v_per_unit[i]), QZ_GYRO_SENSITIVITY_MIN, QZ_GYRO_SENSITIVITY_MAX)) {
            return QZ_ERR_ARG;
        }
        for (int j = 0; j < 3; j++) {
            if (!in_range(s->cal_matrix[i][j], -QZ_GYRO_CAL_MATRIX_MAX, QZ_GYRO_CAL_MATRIX_MAX)) {
                return QZ_ERR_ARG;
            }
        }
    }
    return QZ_OK;
}

QzStatus qz_gyro_set_axis_calibration(QzGyroSettings *s, const float m[3], const float b[3])
{
    for (int i = 0; i < 3; i++) {
        if (!isfinite(m[i]) || !isfinite(b[i]) || !(fabsf(m[i]) > 1e-12f)) {
            return QZ_ERR_ARG;
        }
    }
    for (int i = 0; i < 3; i++) {
        s->cal_bias[i] = b[i];
        for (int j = 0; j < 3; j++) {
            s->cal_matrix[i][j] = i == j ? QZ_RAD_PER_DEG / m[i] : 0.0f;
        }
    }
    return QZ_OK;
}

QzGyroSample qz_gyro_convert(const QzGyroSettings *s, const uint16_t counts[3])
{
    QzGyroSample out;
    qz_gyro_convert_into(s, counts, &out);
    return out;
}

void qz_gyro_convert_into(const QzGyroSettings *s, const uint16_t counts[3], QzGyroSample *out)
{
    float reading[3];
    float volts_per_count = s->adc_vref_v / (float)s->adc_full_scale;
    uint8_t saturated = 0;
    for (int i = 0; i < 3; i++) {
        uint16_t c = counts[i] > s->adc_full_scale ? s->adc_full_scale : counts[i];
        if (c <= s->rail_margin_counts || c >= s->adc_full_scale - s->rail_margin_counts) {
            saturated = (uint8_t)(saturated | (1u << i));
        }
        reading[i] = ((float)c * volts_per_count - s->zero_rate_v[i]) / s->sensitivity_v_per_unit[i];
    }
    float centred[3];
    for (int i = 0; i < 3; i++) {
        centred[i] = reading[i] - s->cal_bias[i];
    }
    float rate[3];
    for (int i = 0; i < 3; i++) {
        rate[i] = s->cal_matrix[i][0] * centred[0] + s->cal_matrix[i][1] * centred[1] +
                  s->cal_matrix[i][2] * centred[2];
    }
    out->reading = (QzVec3){reading[0], reading[1], reading[2]};
    out->rate = (QzVec3){rate[0], rate[1], rate[2]};
    out->saturated = saturated;
}
