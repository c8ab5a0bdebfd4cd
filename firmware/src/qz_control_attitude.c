/* The attitude loop and the stick mappings (see qz_control.h). */
#include "quetzal/qz_control.h"
#include "qz_clamp.h"

#include <math.h>


/* A stick in [-1, 1]; NaN (a lost or garbled input) reads as centred. */
static float stick(float v) { return v > -1.0f ? (v < 1.0f ? v : 1.0f) : (v <= -1.0f ? -1.0f : 0.0f); }

/*
 * atan2(y, x) for x >= 0 and (x, y) not both 0, in [-pi/2, pi/2]: an odd polynomial of degree 17
 * for atan on [0, 1] (fitted here for this use, relative error 5e-8; 1.2e-7 rad in float), and
 * atan(t) = pi/2 - atan(1/t) above: no library call, about 50 instructions on the Cortex-M4.
 */
static float atan2_right(float y, float x)
{
    float ay = fabsf(y);
    bool swap = ay > x;
    float t = swap ? x / ay : ay / x;
    float t2 = t * t;
    float p = 2.993516624e-03f;
    p = p * t2 - 1.674902253e-02f;
    p = p * t2 + 4.398581013e-02f;
    p = p * t2 - 7.631067932e-02f;
    p = p * t2 + 1.070890650e-01f;
    p = p * t2 - 1.422318220e-01f;
    p = p * t2 + 1.999535114e-01f;
    p = p * t2 - 3.333321810e-01f;
    p = p * t2 + 1.0f;
    float a = t * p;
    a = swap ? 1.5707963f - a : a;
    return y < 0.0f ? -a : a;
}

static bool quat_finite(QzQuat q) { return isfinite(q.w) && isfinite(q.x) && isfinite(q.y) && isfinite(q.z); }

QzVec3 qz_control_attitude_error(QzQuat q, QzQuat q_sp)
{
    /* q_e = q^-1 * q_sp = q_tilt * q_yaw with q_tilt = [a^2, tx, ty, 0] / a, q_yaw = [w, 0, 0, z] / a,
     * a^2 = w^2 + z^2 (expand the product and match terms). Both parts keep the factor a below,
     * as atan2 and the direction need only ratios: no division by a, no square root of it. */
    QzQuat e = qz_quat_mul(qz_quat_conj(q), q_sp);
    float a2 = e.w * e.w + e.z * e.z;
    if (!(a2 > 1e-10f)) {
        /* Within float resolution of 180 degrees of tilt (or a NaN): all of it is tilt, about the
         * axis (x, y), which is then a unit vector. */
        float s = sqrtf(e.x * e.x + e.y * e.y);
        if (!(s > 0.0f)) {
            return qz_vec3(0.0f, 0.0f, 0.0f);
        }
        float k = 2.0f * atan2_right(s, sqrtf(a2)) / s;
        return qz_vec3(k * e.x, k * e.y, 0.0f);
    }
    float tx = e.w * e.x - e.y * e.z;
    float ty = e.w * e.y + e.x * e.z;
    float s = sqrtf(tx * tx + ty * ty); /* a sin(tilt / 2); a cos(tilt / 2) is a2 */
    /* angle / s -> 2 / a2 as the tilt vanishes (atan2(s, c) / s -> 1 / c). */
    float k = s > 1e-12f ? 2.0f * atan2_right(s, a2) / s : 2.0f / a2;
    /* The shorter way round for yaw: w >= 0 (and +pi, turning right, when exactly half a turn). */
    float w = e.w, z = e.z;
    if (w < 0.0f || (w == 0.0f && z < 0.0f)) {
        w = -w;
        z = -z;
    }
    return qz_vec3(k * tx, k * ty, 2.0f * atan2_right(z, w));
}

static QzVec3 limit(const QzControlSettings *s, QzVec3 r)
{
    return qz_vec3(qz_clampf(r.x, -s->rate_max_rad_s[0], s->rate_max_rad_s[0]),
                   qz_clampf(r.y, -s->rate_max_rad_s[1], s->rate_max_rad_s[1]),
                   qz_clampf(r.z, -s->rate_max_rad_s[2], s->rate_max_rad_s[2]));
}

QzVec3 qz_control_attitude(const QzControl *c, QzQuat q, QzQuat q_sp, QzVec3 ff)
{
    if (!quat_finite(q) || !quat_finite(q_sp) || !qz_vec3_is_finite(ff)) {
        return qz_vec3(0.0f, 0.0f, 0.0f);
    }
    const QzControlSettings *s = &c->settings;
    QzVec3 e = qz_control_attitude_error(q, q_sp);
    return limit(s, qz_vec3(s->att_p[0] * e.x + ff.x, s->att_p[1] * e.y + ff.y, s->att_p[2] * e.z + ff.z));
}

/* sin and cos of |x| <= pi/4 by their series to x^11 (error < 3e-9): stick setpoints are half-angles
 * of at most pi/4, and this saves two library calls each. */
static void sincos_small(float x, float *sn, float *cs)
{
    if (!(fabsf(x) <= 0.7853982f)) {
        *sn = sinf(x);
        *cs = cosf(x);
        return;
    }
    float x2 = x * x;
    float sn_ = 1.0f - x2 * (1.0f / 110.0f); /* Horner form of the series, innermost first */
    sn_ = 1.0f - x2 * (1.0f / 72.0f) * sn_;
    sn_ = 1.0f - x2 * (1.0f / 42.0f) * sn_;
    sn_ = 1.0f - x2 * (1.0f / 20.0f) * sn_;
    *sn = x * (1.0f - x2 * (1.0f / 6.0f) * sn_);
    float cs_ = 1.0f - x2 * (1.0f / 90.0f);
    cs_ = 1.0f - x2 * (1.0f / 56.0f) * cs_;
    cs_ = 1.0f - x2 * (1.0f / 30.0f) * cs_;
    cs_ = 1.0f - x2 * (1.0f / 12.0f) * cs_;
    *cs = 1.0f - x2 * 0.5f * cs_;
}

/* The yaw of the 3-2-1 angles as a quaternion about world z, from the body x axis's horizontal
 * part (cos psi, sin psi) by the half-angle identity (1 + c, s) = 2 cos(psi/2) (cos, sin)(psi/2),
 * or (s, 1 - c) when c < 0, where the first form loses precision. */
static QzQuat heading_of(QzQuat q)
{
    float hx = 1.0f - 2.0f * (q.y * q.y + q.z * q.z);
    float hy = 2.0f * (q.x * q.y + q.w * q.z);
    float n = sqrtf(hx * hx + hy * hy);
    if (!(n > 1e-6f)) {
        return qz_quat_identity(); /* nose straight up or down: no heading to keep */
    }
    float w = hx >= 0.0f ? n + hx : hy;
    float z = hx >= 0.0f ? hy : n - hx;
    float inv = 1.0f / sqrtf(w * w + z * z);
    return (QzQuat){w * inv, 0.0f, 0.0f, z * inv};
}

QzQuat qz_control_tilt_setpoint(QzQuat q, float roll, float pitch)
{
    float sr, cr, sp, cp;
    sincos_small(0.5f * roll, &sr, &cr);
    sincos_small(0.5f * pitch, &sp, &cp);
    QzQuat tilt = {cp * cr, cp * sr, sp * cr, -sp * sr}; /* q_y(pitch) * q_x(roll) */
    return qz_quat_mul(heading_of(q), tilt);
}

QzVec3 qz_control_stabilized(const QzControl *c, QzQuat q, float roll_stick, float pitch_stick,
                             float yaw_stick)
{
    const QzControlSettings *s = &c->settings;
    if (!quat_finite(q)) {
        return qz_vec3(0.0f, 0.0f, 0.0f);
    }
    QzQuat q_sp = qz_control_tilt_setpoint(q, stick(roll_stick) * s->max_tilt_rad,
                                           stick(pitch_stick) * s->max_tilt_rad);
    QzVec3 e = qz_control_attitude_error(q, q_sp);
    /* The setpoint's heading is the current one, so e.z is only the second-order twist of the
     * tilt: yaw follows the stick's rate instead. */
    return limit(s, qz_vec3(s->att_p[0] * e.x, s->att_p[1] * e.y, stick(yaw_stick) * s->stab_yaw_rate_rad_s));
}

QzVec3 qz_control_rate_setpoint(const QzControlSettings *s, float roll_stick, float pitch_stick,
                                float yaw_stick)
{
    return qz_vec3(stick(roll_stick) * s->acro_rate_rad_s[0], stick(pitch_stick) * s->acro_rate_rad_s[1],
                   stick(yaw_stick) * s->acro_rate_rad_s[2]);
}
