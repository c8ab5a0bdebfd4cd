/*
 * PREFLIGHT_CALIBRATION's gyro bias at rest, on board: readings averaged over a still window,
 * retried a few times when the vehicle moves (the limits: docs/link.md). An algorithm of its own,
 * apart from the command that starts it (qz_node_commands.c) and the tick that feeds it.
 */
#include "qz_node_calibration.h"
#include "qz_node_params.h"

#include <math.h>

/* A still window of this long (and at least this many samples), tried at most this many times.
 * Still: per axis, the standard deviation of the calibrated rate below EST_REST_GYR and of the
 * specific force below EST_REST_ACC, no saturated sample, and the mean rate below kMaxMeanRate
 * (a turning rate table is steady but not at rest). */
static const float kWindowS = 2.0f;
static const uint32_t kMinSamples = 10u;
static const uint8_t kAttempts = 3u;
static const float kMaxMeanRate = 0.35f; /* rad/s, 20 deg/s: a bias beyond it is a broken gyro */

void qz_node_calibration_window(QzGyroCalibration *g, uint64_t time_us)
{
    g->attempt++;
    g->window_start_us = time_us;
    g->samples = 0u;
    for (int i = 0; i < 3; i++) {
        g->sum_reading[i] = 0.0f;
        g->rate_ref[i] = g->rate_sum[i] = g->rate_sq[i] = 0.0f;
        g->acc_ref[i] = g->acc_sum[i] = g->acc_sq[i] = 0.0f;
    }
}

void qz_node_calibration_finish(QzNode *n, uint8_t result)
{
    n->calibrate_gyro_pending = false;
    if (result == MAV_RESULT_ACCEPTED) {
        n->gyro_calibrated = true; /* an arming check of the supervisor */
    }
    qz_node_ack(n, MAV_CMD_PREFLIGHT_CALIBRATION, result, 100u, n->gyro_cal.requester_system,
                n->gyro_cal.requester_component);
}

static void add(float *ref, float *sum, float *sq, float x, bool first)
{
    if (first) {
        *ref = x;
    }
    float d = x - *ref;
    *sum += d;
    *sq += d * d;
}

/* Standard deviation from the shifted sums (population form; the window has >= 10 samples). */
static float spread(float sum, float sq, float n)
{
    float mean = sum / n;
    float var = sq / n - mean * mean;
    return var > 0.0f ? sqrtf(var) : 0.0f;
}

static bool window_still(const QzNode *n, const QzGyroCalibration *g)
{
    const QzAhrsSettings *a = &n->vehicle.settings.ahrs;
    float k = (float)g->samples;
    for (int i = 0; i < 3; i++) {
        float mean_rate = g->rate_ref[i] + g->rate_sum[i] / k;
        if (spread(g->rate_sum[i], g->rate_sq[i], k) > a->rest_gyr_rad_s ||
            spread(g->acc_sum[i], g->acc_sq[i], k) > a->rest_acc_mps2 || fabsf(mean_rate) > kMaxMeanRate) {
            return false;
        }
    }
    return true;
}

/* The window's mean reading is the bias: with it, the calibrated rate at rest is zero. */
static void store_bias(QzNode *n, const QzGyroCalibration *g)
{
    int b0 = qz_params_find("CAL_GYRO_B0");
    QzText t;
    qz_text_init(&t);
    qz_text_str(&t, "Gyro calibration done: bias");
    for (int i = 0; i < 3 && b0 >= 0; i++) {
        float bias = g->sum_reading[i] / (float)g->samples;
        QzText why;
        /* Saved with the last axis, so a failure on one axis leaves the store as it was. */
        if (qz_node_param_change(n, (size_t)(b0 + i), bias, i == 2, &why) != QZ_OK) {
            qz_node_calibration_finish(n, MAV_RESULT_FAILED);
            qz_link_text(qz_node_link(n), MAV_SEVERITY_WARNING, why.s);
            return;
        }
        qz_text_str(&t, " ");
        qz_text_fixed(&t, bias, 3);
    }
    qz_node_calibration_finish(n, MAV_RESULT_ACCEPTED);
    qz_link_text(qz_node_link(n), MAV_SEVERITY_INFO, t.s);
}

void qz_node_calibration_tick(QzNode *n, uint64_t time_us, const QzVehicleOutputs *vo)
{
    QzGyroCalibration *g = &n->gyro_cal;
    bool moving = vo->imu.gyro.saturated != 0u || vo->imu.acc.saturated != 0u;
    if (!moving) {
        const float rate[3] = {vo->imu.gyro.rate.x, vo->imu.gyro.rate.y, vo->imu.gyro.rate.z};
        const float acc[3] = {vo->imu.acc.rate.x, vo->imu.acc.rate.y, vo->imu.acc.rate.z};
        const float reading[3] = {vo->imu.gyro.reading.x, vo->imu.gyro.reading.y, vo->imu.gyro.reading.z};
        for (int i = 0; i < 3; i++) {
            add(&g->rate_ref[i], &g->rate_sum[i], &g->rate_sq[i], rate[i], g->samples == 0u);
            add(&g->acc_ref[i], &g->acc_sum[i], &g->acc_sq[i], acc[i], g->samples == 0u);
            g->sum_reading[i] += reading[i];
        }
        g->samples++;
        if ((float)(time_us - g->window_start_us) * 1e-6f < kWindowS || g->samples < kMinSamples) {
            return;
        }
        if (window_still(n, g)) {
            store_bias(n, g);
            return;
        }
    }
    if (g->attempt >= kAttempts) {
        qz_node_calibration_finish(n, MAV_RESULT_FAILED);
        qz_link_text(qz_node_link(n), MAV_SEVERITY_WARNING, "Gyro calibration failed: the vehicle moved");
        return;
    }
    QzText t;
    qz_text_init(&t);
    qz_text_str(&t, "Gyro calibration: moving, try ");
    qz_text_int(&t, g->attempt + 1);
    qz_text_str(&t, " of ");
    qz_text_int(&t, kAttempts);
    qz_link_text(qz_node_link(n), MAV_SEVERITY_INFO, t.s);
    qz_node_calibration_window(g, time_us);
}

