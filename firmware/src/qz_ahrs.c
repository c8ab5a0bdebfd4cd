/*
 * Quetzal's gyro + accelerometer attitude estimator (see qz_ahrs.h): settings, initialisation and
 * the outputs that are not on the per-sample path. The per-sample path is qz_ahrs_update.c.
 */
#include "quetzal/qz_ahrs.h"
#include "quetzal/qz_units.h"

#include <math.h>

/* Earth z-up (x, y arbitrary) to NED: half a turn about (1, 1, 0)/sqrt(2) swaps x, y, flips z. */
static const QzQuat kZupToNed = {0.0f, 0.70710678f, 0.70710678f, 0.0f};

/* The general tune: cross-validated on BROAD (docs/attitude.md), it beats VQF there. */
QzAhrsSettings qz_ahrs_default_settings(void)
{
    QzAhrsSettings s = {
        .tau_acc_s = 6.0f,
        .tau_rate_ref_rad_s = 0.17453292f, /* 10 deg/s: a 0.3 % scale error against 0.03 deg/s of bias drift */
        .bias_tau_rest_s = 3.0f,
        .bias_tau_motion_s = 300.0f,
        .bias_max_rad_s = 0.0872665f,   /* 5 deg/s */
        .rest_gyr_rad_s = 0.0349066f,   /* 2 deg/s */
        .rest_acc_mps2 = 0.5f,
        .rest_time_s = 1.5f,
        .rest_filter_tau_s = 0.5f,
        .acc_range_mps2 = 156.9f,       /* 16 g */
        .gyro_range_rad_s = 34.9f,      /* 2000 deg/s */
        .gravity_mps2 = QZ_G_MPS2,
        .latency_s = 0.0f,
    };
    return s;
}

/* A hovering vehicle hardly turns about horizontal axes, so the general tune's tau stays near 6 s and
 * passes more gyro drift and not yet learnt bias than a 3 s filter: in the closed loop the absolute
 * attitude error grows from 0.22 to 0.38 deg, the roll 10 ms after arming from 2.1 to 4.5 deg
 * (docs/attitude.md). A constant 3 s keeps both, and arming (converged: 2 tau_acc) at 6 s. */
QzAhrsSettings qz_ahrs_flight_settings(void)
{
    QzAhrsSettings s = qz_ahrs_default_settings();
    s.tau_acc_s = 3.0f;
    s.tau_rate_ref_rad_s = 0.0f;
    return s;
}

/* Coefficient of the one-pole low-pass y += k (x - y) with time constant tau at period dt. */
static float one_pole(float tau, float dt) { return 1.0f - expf(-dt / tau); }

static bool positive(float x) { return x > 0.0f && isfinite(x); }
static bool non_negative(float x) { return x >= 0.0f && isfinite(x); }

static bool in_range(float x, float lo, float hi) { return x >= lo && x <= hi; } /* false for NaN */

QzStatus qz_ahrs_check_settings(const QzAhrsSettings *s)
{
    if (!in_range(s->tau_acc_s, QZ_AHRS_TAU_ACC_MIN_S, QZ_AHRS_TAU_ACC_MAX_S) ||
        !in_range(s->tau_rate_ref_rad_s, 0.0f, QZ_AHRS_TAU_RATE_MAX_RAD_S) ||
        !in_range(s->bias_tau_rest_s, QZ_AHRS_BIAS_TAU_REST_MIN_S, QZ_AHRS_BIAS_TAU_REST_MAX_S) ||
        !in_range(s->bias_tau_motion_s, 0.0f, QZ_AHRS_BIAS_TAU_MOTION_MAX_S) ||
        !in_range(s->bias_max_rad_s, 0.0f, QZ_AHRS_BIAS_LIMIT_MAX_RAD_S) ||
        !in_range(s->rest_gyr_rad_s, QZ_AHRS_REST_GYR_MIN_RAD_S, QZ_AHRS_REST_GYR_MAX_RAD_S) ||
        !in_range(s->rest_acc_mps2, QZ_AHRS_REST_ACC_MIN_MPS2, QZ_AHRS_REST_ACC_MAX_MPS2) ||
        !in_range(s->rest_time_s, 0.0f, QZ_AHRS_REST_TIME_MAX_S) ||
        !in_range(s->rest_filter_tau_s, QZ_AHRS_REST_TAU_MIN_S, QZ_AHRS_REST_TAU_MAX_S) ||
        !in_range(s->acc_range_mps2, QZ_AHRS_ACC_RANGE_MIN_MPS2, QZ_AHRS_ACC_RANGE_MAX_MPS2) ||
        !in_range(s->gyro_range_rad_s, QZ_AHRS_GYRO_RANGE_MIN_RAD_S, QZ_AHRS_GYRO_RANGE_MAX_RAD_S) ||
        !in_range(s->gravity_mps2, QZ_AHRS_GRAVITY_MIN_MPS2, QZ_AHRS_GRAVITY_MAX_MPS2) ||
        !in_range(s->latency_s, 0.0f, QZ_AHRS_LATENCY_MAX_S)) {
        return QZ_ERR_ARG;
    }
    return QZ_OK;
}

QzStatus qz_ahrs_init(QzAhrs *a, const QzAhrsSettings *s, float dt_s)
{
    if (!(dt_s > 0.0f && dt_s <= 1.0f) || !positive(s->tau_acc_s) || !non_negative(s->tau_rate_ref_rad_s) ||
        !positive(s->bias_tau_rest_s) || !non_negative(s->bias_tau_motion_s) || !non_negative(s->bias_max_rad_s) ||
        !positive(s->rest_gyr_rad_s) || !positive(s->rest_acc_mps2) || !non_negative(s->rest_time_s) ||
        !positive(s->rest_filter_tau_s) || !positive(s->acc_range_mps2) ||
        !positive(s->gyro_range_rad_s) || !positive(s->gravity_mps2) || !non_negative(s->latency_s) ||
        s->latency_s > QZ_AHRS_LATENCY_MAX_S || s->tau_acc_s < 2.0f * dt_s) {
        return QZ_ERR_ARG;
    }
    a->settings = *s;
    a->dt_s = dt_s;
    /* Second-order Butterworth low-pass at sqrt(2) / (2 pi tau) (the cut-off VQF ties to its time
     * constant): natural frequency sqrt(2) / tau, damping 1/sqrt(2). It is integrated in delta
     * (state-variable) form, semi-implicit: a direct-form biquad at fc/fs ~ 1e-4 loses the signal
     * to float rounding, this form only adds small increments to the filtered value. */
    a->k_pos = dt_s * 2.0f / (s->tau_acc_s * s->tau_acc_s);
    a->k_vel = dt_s * 2.0f / s->tau_acc_s;
    a->k_rest = one_pole(s->rest_filter_tau_s, dt_s);
    a->k_rest_fast = one_pole(0.2f * s->rest_filter_tau_s, dt_s);
    a->k_bias_rest = one_pole(s->bias_tau_rest_s, dt_s);
    a->k_bias_motion = s->bias_tau_motion_s > 0.0f ? 1.0f / s->bias_tau_motion_s : 0.0f;
    /* The rate that drifts the quasi-inertial frame matters over the filter's memory, tau_acc_s. */
    a->k_rate = one_pole(s->tau_acc_s, dt_s);
    a->inv_rate_ref = s->tau_rate_ref_rad_s > 0.0f ? 1.0f / s->tau_rate_ref_rad_s : 0.0f;
    float most = s->tau_acc_s / (2.0f * dt_s); /* tau >= 2 dt: tau_acc / tau = gain^(1/3) <= most */
    a->tau_gain_max = most * most * most;
    qz_ahrs_reset(a);
    return QZ_OK;
}

void qz_ahrs_reset(QzAhrs *a)
{
    QzVec3 zero = {0.0f, 0.0f, 0.0f};
    a->q_gyr = qz_quat_identity();
    a->q_inc = kZupToNed; /* the identity of the z-up frame */
    a->acc_lp_i = zero;
    a->inv_norm = 0.0f;
    a->rate_h_lp = 0.0f;
    a->tau_ratio = 1.0f;
    a->acc_lp_rate = zero;
    a->bias = zero;
    a->rate = zero;
    a->rest_gyr_lp = zero;
    a->rest_acc_lp = zero;
    a->rest_gyr_f = zero;
    a->rest_acc_f = zero;
    a->rest_s = 0.0f;
    a->init_s = 0.0f;
    a->initialised = false;
    a->flags = 0;
}

/* q_zn* (x) q_NED written out: a general product would multiply q_zn's two zeros too (float code
 * cannot drop them), which costs flash for nothing. */
QzQuat qz_ahrs_quat_zup(const QzAhrs *a)
{
    QzQuat q = qz_ahrs_quat(a);
    float h = kZupToNed.x;
    QzQuat r = {h * q.x + h * q.y, -(h * q.w) - h * q.z, h * q.z - h * q.w, h * q.x - h * q.y};
    return r;
}

float qz_ahrs_tau_acc(const QzAhrs *a) { return a->settings.tau_acc_s * a->tau_ratio; }

bool qz_ahrs_at_rest(const QzAhrs *a) { return a->rest_s >= a->settings.rest_time_s; }

float qz_ahrs_still_s(const QzAhrs *a) { return a->rest_s; }

bool qz_ahrs_converged(const QzAhrs *a) { return a->initialised && a->init_s >= 2.0f * a->settings.tau_acc_s; }

void qz_ahrs_hold_rest(QzAhrs *ahrs)
{
    ahrs->rest_s = 0.0f;
}
