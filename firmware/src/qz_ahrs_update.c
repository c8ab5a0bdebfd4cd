/*
 * The estimator's per-sample path (see qz_ahrs.h; settings and initialisation in qz_ahrs.c).
 *
 * It is written out on scalars rather than through qz_math's by-value helpers, and shaped for
 * a short dependency chain: it runs at kHz rates on a microcontroller, and on the host a chain
 * through two square roots and four divisions per sample used to bound the batch call. There is
 * no square root or division on a normal sample now: unit norms are restored by first-order
 * factors computed beside the products they scale, 1/|y| is tracked by a Newton step, and the
 * inclination correction uses its small-angle form. qz_math stays the reference in the tests.
 */
/* gcc's SLP vectorizer (on from -O2 in gcc 12) packs pairs of the state's x/y/z lanes, and not
 * the same pairs everywhere: a (y, z) load then straddles the (x, y) and (z, w) stores of the
 * sample before, and each such load waits for a failed store-to-load forwarding on the path
 * carried from sample to sample. Without it the host batch call takes 0.78x the time (gcc 12,
 * x86-64, -O3; the results are bit-identical). Only this file: the paper's RK4 gains from SLP.
 * Cortex-M4F has no float SIMD, and other compilers do not read this pragma. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#pragma GCC optimize("no-tree-slp-vectorize")
#endif

#include "quetzal/qz_ahrs.h"
#include "qz_clamp.h"

#include "quetzal/qz_euler.h"

#include <math.h>

static float norm2(QzQuat q) { return (q.w * q.w + q.x * q.x) + (q.y * q.y + q.z * q.z); }

/* exp(v / 2) = (c, k v) for a rotation vector v; a series for the small angles of a fast loop. */
static inline void half_exp(float t2, float *c, float *k)
{
    if (t2 < 0.09f) { /* |v| < 0.3 rad: truncation below 1e-8 */
        *c = 1.0f - t2 * (1.0f / 8.0f) + t2 * t2 * (1.0f / 384.0f);
        *k = 0.5f - t2 * (1.0f / 48.0f) + t2 * t2 * (1.0f / 3840.0f);
    } else {
        float t = sqrtf(t2);
        *c = cosf(0.5f * t);
        *k = sinf(0.5f * t) / t;
    }
}

/*
 * q_gyr <- q_gyr * exp(w dt / 2), pulled back to unit norm by the first-order factor
 * 1.5 - |q|^2 / 2 of the *old* q (the step itself is unit): computed beside the product rather
 * than after it, it stays off the update's longest dependency chain, and a norm error e still
 * becomes O(e^2) at every step.
 */
static void integrate(QzAhrs *a, QzVec3 w)
{
    float dt = a->dt_s;
    float vx = w.x * dt, vy = w.y * dt, vz = w.z * dt, c, k;
    half_exp(vx * vx + vy * vy + vz * vz, &c, &k);
    float dx = vx * k, dy = vy * k, dz = vz * k;
    QzQuat q = a->q_gyr;
    float s = 1.5f - 0.5f * norm2(q);
    QzQuat r = {
        (q.w * c - q.x * dx - q.y * dy - q.z * dz) * s,
        (q.w * dx + q.x * c + q.y * dz - q.z * dy) * s,
        (q.w * dy - q.x * dz + q.y * c + q.z * dx) * s,
        (q.w * dz + q.x * dy - q.y * dx + q.z * c) * s,
    };
    a->q_gyr = r;
}


static void clamp_bias(QzAhrs *a, float bx, float by, float bz)
{
    float lim = a->settings.bias_max_rad_s;
    a->bias.x = qz_clampf(bx, -lim, lim);
    a->bias.y = qz_clampf(by, -lim, lim);
    a->bias.z = qz_clampf(bz, -lim, lim);
}

/* Rest: gyro and accelerometer stay near their own recent means; there the gyro mean is the bias.
 * The samples are smoothed first (a fifth of rest_filter_tau_s) so that the comparison sees the
 * noise in a fixed band: raw samples carry noise density x sqrt(rate), which at 1 kHz alone
 * exceeds a 2 deg/s threshold, and the same settings must hold at any sample rate. */
/* One step of a first-order low-pass: y follows x by the fraction k. Same operations, in the same
 * order, as writing it out per axis (no fused multiply-add: the core builds with ISO C11). */
static inline QzVec3 follow(QzVec3 y, QzVec3 x, float k)
{
    y.x += k * (x.x - y.x);
    y.y += k * (x.y - y.y);
    y.z += k * (x.z - y.z);
    return y;
}

static void detect_rest(QzAhrs *a, QzVec3 g_raw, QzVec3 f_raw)
{
    QzVec3 g = a->rest_gyr_f = follow(a->rest_gyr_f, g_raw, a->k_rest_fast);
    QzVec3 f = a->rest_acc_f = follow(a->rest_acc_f, f_raw, a->k_rest_fast);
    QzVec3 gl = a->rest_gyr_lp = follow(a->rest_gyr_lp, g, a->k_rest);
    QzVec3 fl = a->rest_acc_lp = follow(a->rest_acc_lp, f, a->k_rest);
    float dgx = g.x - gl.x, dgy = g.y - gl.y, dgz = g.z - gl.z;
    float dfx = f.x - fl.x, dfy = f.y - fl.y, dfz = f.z - fl.z;
    float tg = a->settings.rest_gyr_rad_s, tf = a->settings.rest_acc_mps2;
    /* A steady spin (a turntable) is as steady as rest: the mean rate must also be a plausible bias. */
    float lim = a->settings.bias_max_rad_s;
    bool still = dgx * dgx + dgy * dgy + dgz * dgz < tg * tg && dfx * dfx + dfy * dfy + dfz * dfz < tf * tf &&
                 fabsf(gl.x) <= lim && fabsf(gl.y) <= lim && fabsf(gl.z) <= lim;
    if (!still) {
        a->rest_s = 0.0f;
        return;
    }
    a->rest_s += a->dt_s;
    if (a->rest_s >= a->settings.rest_time_s) {
        float kb = a->k_bias_rest;
        clamp_bias(a, a->bias.x + kb * (gl.x - a->bias.x), a->bias.y + kb * (gl.y - a->bias.y),
                   a->bias.z + kb * (gl.z - a->bias.z));
    }
}

/*
 * The first usable sample fixes the inclination at once and starts the filters in steady state.
 * The starting attitude is chosen with zero heading in NED, so a vehicle's estimate starts
 * pointing "north": roll and pitch from the specific force f = g (sin th, -sin ph cos th,
 * -cos ph cos th) of a body at rest in FRD axes.
 */
static void initialise(QzAhrs *a, QzVec3 g, bool gyro_ok, QzVec3 f)
{
    QzEuler tilt = {0.0f, atan2f(f.x, sqrtf(f.y * f.y + f.z * f.z)), atan2f(-f.y, -f.z)};
    QzQuat ned = qz_euler_to_quat(tilt);
    QzVec3 zero = {0.0f, 0.0f, 0.0f};
    a->q_inc = ned;
    a->q_gyr = qz_quat_identity();
    a->acc_lp_i = f;
    a->inv_norm = 1.0f / sqrtf(f.x * f.x + f.y * f.y + f.z * f.z);
    a->acc_lp_rate = zero;
    a->rate_h_lp = 0.0f;
    a->tau_ratio = 1.0f;
    a->rest_gyr_lp = gyro_ok ? g : zero;
    a->rest_acc_lp = f;
    a->rest_gyr_f = a->rest_gyr_lp;
    a->rest_acc_f = f;
    a->initialised = true;
}

/* 1 + W / ref, capped so that tau stays at or above 2 sample periods. */
static inline float tau_gain(const QzAhrs *a)
{
    float gain = 1.0f + a->rate_h_lp * a->inv_rate_ref;
    return gain < a->tau_gain_max ? gain : a->tau_gain_max;
}

/*
 * The rotation-adaptive time constant (docs/attitude.md). A gyro scale error e tilts the
 * quasi-inertial frame's vertical at up to e |w_h|, w_h the rate about horizontal axes (a turn about
 * the vertical moves no gravity), and the filter lags that drift by tau; a linear acceleration of a
 * body that does not travel far gets through the 2nd-order low-pass as 1/tau^2. Minimising
 * (e W + b) tau + k / tau^2 gives tau = tau_acc (1 + W / ref)^(-1/3), ref = b / e. w is the rate
 * in the quasi-inertial frame, y the filtered specific force there, inv its 1/|y|.
 */
static void adapt_tau(QzAhrs *a, float wx, float wy, float wz, QzVec3 y, float inv)
{
    float up = (wx * y.x + wy * y.y + wz * y.z) * inv;
    float h2 = (wx * wx + wy * wy + wz * wz) - up * up;
    float wh = h2 > 0.0f ? sqrtf(h2) : 0.0f;
    a->rate_h_lp += a->k_rate * (wh - a->rate_h_lp);
    float gain = tau_gain(a), r = a->tau_ratio;
    /* r = gain^(-1/3) by one Newton step from the last value (W moves slowly); exact after a jump. */
    float x = gain * r * r * r;
    a->tau_ratio = x > 0.98f && x < 1.02f ? r * (4.0f - x) * (1.0f / 3.0f) : 1.0f / cbrtf(gain);
}

/* Filters the specific force in the quasi-inertial frame and turns the result onto the vertical. */
static void correct(QzAhrs *a, QzVec3 f)
{
    /* R(q_gyr), body to quasi-inertial; doubling the factors first (exact) shortens each entry. */
    QzQuat g = a->q_gyr;
    float gx2 = g.x + g.x, gy2 = g.y + g.y, gz2 = g.z + g.z;
    float xx = g.x * gx2, yy = g.y * gy2, zz = g.z * gz2, xy = g.x * gy2, xz = g.x * gz2, yz = g.y * gz2;
    float wx = g.w * gx2, wy = g.w * gy2, wz = g.w * gz2;
    float g0 = 1.0f - (yy + zz), g1 = xy - wz, g2 = xz + wy;
    float g3 = xy + wz, g4 = 1.0f - (xx + zz), g5 = yz - wx;
    float g6 = xz - wy, g7 = yz + wx, g8 = 1.0f - (xx + yy);
    float ix = g0 * f.x + g1 * f.y + g2 * f.z;
    float iy = g3 * f.x + g4 * f.y + g5 * f.z;
    float iz = g6 * f.x + g7 * f.y + g8 * f.z;

    QzVec3 y = a->acc_lp_i, v = a->acc_lp_rate;
    float kp = a->k_pos, kv = a->k_vel, dt = a->dt_s;
    float inv_ref = a->inv_rate_ref;
    if (inv_ref > 0.0f) {
        /* tau = tau_acc r: 2 dt / tau^2 = k_pos g r and 2 dt / tau = k_vel g r^2 with g r^3 = 1. The
         * last sample's r keeps the square root of adapt_tau off this sample's chain. */
        float gain = tau_gain(a), r = a->tau_ratio;
        kp *= gain * r;
        kv *= gain * r * r;
    }
    v.x += kp * (ix - y.x) - kv * v.x;
    v.y += kp * (iy - y.y) - kv * v.y;
    v.z += kp * (iz - y.z) - kv * v.z;
    y.x += dt * v.x;
    y.y += dt * v.y;
    y.z += dt * v.z;
    a->acc_lp_i = y;
    a->acc_lp_rate = v;

    /* 1/|y| by one Newton step from the last sample's value: y moves by a tiny fraction per
     * sample, so the step lands within float rounding, and the chain has no sqrt or division. */
    float n2 = y.x * y.x + y.y * y.y + y.z * y.z;
    float inv = a->inv_norm;
    float r2 = n2 * inv * inv;
    if (r2 > 0.98f && r2 < 1.02f) {
        inv *= 1.5f - 0.5f * r2;
    } else if (n2 > 0.0f) {
        inv = 1.0f / sqrtf(n2); /* after a jump (start, a long gap): recompute */
    } else {
        return;
    }
    a->inv_norm = inv;

    /* The top two rows of R(q_inc): only the horizontal part of e = R(q_inc) y / |y| is needed. */
    QzQuat q = a->q_inc;
    float qx2 = q.x + q.x, qy2 = q.y + q.y, qz2 = q.z + q.z;
    float i0 = 1.0f - (q.y * qy2 + q.z * qz2), i1 = q.x * qy2 - q.w * qz2, i2 = q.x * qz2 + q.w * qy2;
    float i3 = q.x * qy2 + q.w * qz2, i4 = 1.0f - (q.x * qx2 + q.z * qz2), i5 = q.y * qz2 - q.w * qx2;
    float hinv = 0.5f * inv;
    float en = (i0 * y.x + i1 * y.y + i2 * y.z) * hinv; /* halved: c's components */
    float ee = (i3 * y.x + i4 * y.y + i5 * y.z) * hinv;
    /* The yaw-free rotation c taking e onto up (-z in NED) is about (-e_e, e_n, 0) by asin|e_h|.
     * The correction per sample is tiny, so c = (1, -e_e/2, e_n/2, 0), normalised, is that
     * rotation to third order in the angle (and after a large jump it still turns e up, more
     * slowly). */
    float cx = -ee, cy = en;
    float h = 0.5f * norm2(q);
    float s = (1.5f - h) - h * (cx * cx + cy * cy); /* first-order 1 / |c q| */
    QzQuat r = {(q.w - cx * q.x - cy * q.y) * s, (q.x + cx * q.w + cy * q.z) * s,
                (q.y - cx * q.z + cy * q.w) * s, (q.z + cx * q.y - cy * q.x) * s};
    a->q_inc = r;
    if (inv_ref > 0.0f) {
        adapt_tau(a, g0 * a->rate.x + g1 * a->rate.y + g2 * a->rate.z, g3 * a->rate.x + g4 * a->rate.y + g5 * a->rate.z,
                  g6 * a->rate.x + g7 * a->rate.y + g8 * a->rate.z, y, inv);
    }

    if (a->k_bias_motion > 0.0f && a->rest_s < a->settings.rest_time_s) {
        /* The correction undoes the drift that a bias error e caused: delta ~ -R e dt on the
         * horizontal axes. Fed back with time constant tau_motion, it estimates e. Here
         * delta = 2 (cx, cy, 0), and the 2 is folded into the gain. */
        float km = 2.0f * a->k_bias_motion;
        float jx = (i0 * cx + i3 * cy) * km, jy = (i1 * cx + i4 * cy) * km, jz = (i2 * cx + i5 * cy) * km;
        float bx = g0 * jx + g3 * jy + g6 * jz;
        float by = g1 * jx + g4 * jy + g7 * jz;
        float bz = g2 * jx + g5 * jy + g8 * jz;
        clamp_bias(a, a->bias.x - bx, a->bias.y - by, a->bias.z - bz);
    }
}

void qz_ahrs_update(QzAhrs *a, QzVec3 gyr, QzVec3 acc)
{
    uint8_t flags = 0;
    float range = a->settings.gyro_range_rad_s;
    bool gyro_ok = fabsf(gyr.x) < range && fabsf(gyr.y) < range && fabsf(gyr.z) < range; /* false for NaN */
    if (gyro_ok) {
        QzVec3 w = {gyr.x - a->bias.x, gyr.y - a->bias.y, gyr.z - a->bias.z};
        a->rate = w;
        integrate(a, w);
    } else {
        flags = QZ_AHRS_REJECT_GYRO;
    }

    float n2 = acc.x * acc.x + acc.y * acc.y + acc.z * acc.z;
    float arange = a->settings.acc_range_mps2;
    bool acc_ok = n2 > 1e-6f && fabsf(acc.x) < arange && fabsf(acc.y) < arange && fabsf(acc.z) < arange;
    if (!acc_ok) { /* zero, saturated or NaN: not a usable specific force */
        a->flags = flags | QZ_AHRS_REJECT_ACC;
        a->rest_s = 0.0f;
        return;
    }
    a->flags = flags;
    if (gyro_ok) {
        detect_rest(a, gyr, acc);
    }
    if (!a->initialised) {
        initialise(a, gyr, gyro_ok, acc);
        return;
    }
    a->init_s += a->dt_s;
    correct(a, acc);
}

/* a * b written out: a by-value call of qz_quat_mul costs more than the product on the host. */
static QzQuat mul(QzQuat a, QzQuat b)
{
    QzQuat r = {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
    return r;
}

QzQuat qz_ahrs_quat(const QzAhrs *a)
{
    /* Both factors are kept unit by their updates; their product is unit to float rounding. */
    QzQuat q = mul(a->q_inc, a->q_gyr);
    float lead = a->settings.latency_s;
    if (lead > 0.0f) {
        QzVec3 v = {a->rate.x * lead, a->rate.y * lead, a->rate.z * lead};
        float c, k;
        half_exp(v.x * v.x + v.y * v.y + v.z * v.z, &c, &k);
        QzQuat d = {c, v.x * k, v.y * k, v.z * k};
        q = mul(q, d);
    }
    return q;
}
