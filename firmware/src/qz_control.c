/* The rate loop, the settings and the thrust linearisation (see qz_control.h). */
#include "quetzal/qz_control.h"
#include "qz_clamp.h"

#include <math.h>

QzControlSettings qz_control_default_settings(void)
{
    /* Found on the simulated GAUI 330X (docs/control.md, "Default tune"). */
    QzControlSettings s = {
        .att_p = {14.0f, 14.0f, 4.0f},
        .rate_max_rad_s = {4.0f, 4.0f, 2.0f},
        .rate_p = {0.16f, 0.16f, 0.06f},
        .rate_i = {0.1f, 0.1f, 0.1f},
        .rate_d = {3.0e-3f, 3.0e-3f, 0.0f},
        .rate_ff = {0.0f, 0.0f, 0.0f},
        .i_max_nm = {0.05f, 0.05f, 0.03f},
        .d_cutoff_hz = 20.0f,
        .max_tilt_rad = 0.5235988f,        /* 30 deg: the stand's stops */
        .stab_yaw_rate_rad_s = 1.5707963f, /* 90 deg/s */
        .acro_rate_rad_s = {3.4906585f, 3.4906585f, 1.5707963f}, /* 200, 200, 90 deg/s */
        .thrust_model_factor = 0.6f,       /* fitted to the simulated motor and ESC */
    };
    return s;
}

static bool in_range(float v, float lo, float hi) { return v >= lo && v <= hi; } /* false for NaN */

QzStatus qz_control_check_settings(const QzControlSettings *s)
{
    for (int i = 0; i < 3; i++) {
        /* Roll and pitch need feedback to be stable on the stand; yaw may be left free. */
        float min_p = i < 2 ? QZ_CTL_FEEDBACK_MIN : 0.0f;
        if (!in_range(s->att_p[i], min_p, QZ_CTL_ATT_P_MAX) ||
            !in_range(s->rate_max_rad_s[i], QZ_CTL_RATE_LIMIT_MIN_RAD_S, QZ_CTL_RATE_LIMIT_MAX_RAD_S) ||
            !in_range(s->rate_p[i], min_p, QZ_CTL_RATE_P_MAX) || !in_range(s->rate_i[i], 0.0f, QZ_CTL_RATE_I_MAX) ||
            !in_range(s->rate_d[i], 0.0f, QZ_CTL_RATE_D_MAX) || !in_range(s->rate_ff[i], 0.0f, QZ_CTL_RATE_FF_MAX) ||
            !in_range(s->i_max_nm[i], 0.0f, QZ_CTL_I_LIMIT_MAX_NM) ||
            !in_range(s->acro_rate_rad_s[i], QZ_CTL_RATE_LIMIT_MIN_RAD_S, QZ_CTL_RATE_LIMIT_MAX_RAD_S)) {
            return QZ_ERR_ARG;
        }
    }
    if (!in_range(s->d_cutoff_hz, QZ_CTL_D_CUTOFF_MIN_HZ, QZ_CTL_D_CUTOFF_MAX_HZ) ||
        !in_range(s->max_tilt_rad, QZ_CTL_TILT_MIN_RAD, QZ_CTL_TILT_MAX_RAD) ||
        !in_range(s->stab_yaw_rate_rad_s, QZ_CTL_RATE_LIMIT_MIN_RAD_S, QZ_CTL_RATE_LIMIT_MAX_RAD_S) ||
        !in_range(s->thrust_model_factor, 0.0f, 1.0f)) {
        return QZ_ERR_ARG;
    }
    return QZ_OK;
}

QzStatus qz_control_init(QzControl *c, const QzControlSettings *s, float dt_s)
{
    if (qz_control_check_settings(s) != QZ_OK || !in_range(dt_s, 1e-6f, 1.0f) ||
        !(s->d_cutoff_hz * dt_s < 0.5f)) {
        return QZ_ERR_ARG;
    }
    c->settings = *s;
    c->dt_s = dt_s;
    c->inv_dt = 1.0f / dt_s;
    /* The exact step of dy/dt = wc (x - y) for x held over dt: the same filter at any rate. */
    c->lp_alpha = 1.0f - expf(-6.2831853f * s->d_cutoff_hz * dt_s);
    qz_control_reset(c);
    return QZ_OK;
}

void qz_control_reset(QzControl *c)
{
    c->integral_nm = qz_vec3(0.0f, 0.0f, 0.0f);
    c->rate_lp = qz_vec3(0.0f, 0.0f, 0.0f);
    c->has_rate = false;
}


/* A thrust-model factor outside [0, 1] (or NaN) is read as its nearest valid value (NaN: 0). */
static float factor01(float k) { return k > 0.0f ? (k < 1.0f ? k : 1.0f) : 0.0f; }

/* One axis. The integrator is advanced after its use, so this tick's torque holds the state of
 * the previous one, as a sampled controller would; a limited axis may only unwind. */
static void axis(const QzControl *c, int i, float sp, float rate, float lp_new, float lp_old,
                 bool limited, float *integral, float term[4])
{
    const QzControlSettings *s = &c->settings;
    float e = sp - rate;
    term[0] = s->rate_p[i] * e;
    term[1] = *integral;
    term[2] = -s->rate_d[i] * (lp_new - lp_old) * c->inv_dt;
    term[3] = s->rate_ff[i] * sp;
    float next = qz_clampf(*integral + s->rate_i[i] * e * c->dt_s, -s->i_max_nm[i], s->i_max_nm[i]);
    if (!limited || fabsf(next) < fabsf(*integral)) {
        *integral = next;
    }
}

void qz_control_rate(QzControl *c, QzVec3 sp, QzVec3 rate, uint8_t saturated, QzRateOutput *out)
{
    if (!qz_vec3_is_finite(sp) || !qz_vec3_is_finite(rate)) {
        QzVec3 zero = qz_vec3(0.0f, 0.0f, 0.0f);
        *out = (QzRateOutput){zero, zero, zero, zero, zero};
        return;
    }
    QzVec3 old = c->has_rate ? c->rate_lp : rate;
    QzVec3 lp = qz_vec3_add(old, qz_vec3_scale(qz_vec3_sub(rate, old), c->lp_alpha));
    c->rate_lp = lp;
    c->has_rate = true;
    float t[3][4];
    axis(c, 0, sp.x, rate.x, lp.x, old.x, (saturated & QZ_CONTROL_SAT_ROLL) != 0, &c->integral_nm.x, t[0]);
    axis(c, 1, sp.y, rate.y, lp.y, old.y, (saturated & QZ_CONTROL_SAT_PITCH) != 0, &c->integral_nm.y, t[1]);
    axis(c, 2, sp.z, rate.z, lp.z, old.z, (saturated & QZ_CONTROL_SAT_YAW) != 0, &c->integral_nm.z, t[2]);
    out->p_nm = qz_vec3(t[0][0], t[1][0], t[2][0]);
    out->i_nm = qz_vec3(t[0][1], t[1][1], t[2][1]);
    out->d_nm = qz_vec3(t[0][2], t[1][2], t[2][2]);
    out->ff_nm = qz_vec3(t[0][3], t[1][3], t[2][3]);
    out->torque_nm = qz_vec3(t[0][0] + t[0][1] + t[0][2] + t[0][3], t[1][0] + t[1][1] + t[1][2] + t[1][3],
                             t[2][0] + t[2][1] + t[2][2] + t[2][3]);
}

uint8_t qz_control_saturation(uint8_t mix_flags)
{
    uint8_t sat = 0;
    if ((mix_flags & QZ_MIX_ROLL_PITCH_LIMITED) != 0) {
        sat |= QZ_CONTROL_SAT_ROLL | QZ_CONTROL_SAT_PITCH;
    }
    if ((mix_flags & QZ_MIX_YAW_LIMITED) != 0) {
        sat |= QZ_CONTROL_SAT_YAW;
    }
    return sat;
}

float qz_throttle_for_thrust(float f, float k)
{
    if (!(f > 0.0f)) {
        return 0.0f;
    }
    f = f < 1.0f ? f : 1.0f;
    k = factor01(k);
    float a = 1.0f - k;
    float u = 2.0f * f / (a + sqrtf(a * a + 4.0f * k * f));
    return u < 1.0f ? u : 1.0f; /* rounding at f = 1 */
}

float qz_thrust_for_throttle(float u, float k)
{
    if (!(u > 0.0f)) {
        return 0.0f;
    }
    u = u < 1.0f ? u : 1.0f;
    k = factor01(k);
    return (1.0f - k) * u + k * u * u;
}

void qz_control_motor_throttle(const QzMixerOutput *mix, float k, float throttle[QZ_MOTOR_COUNT])
{
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        throttle[i] = qz_throttle_for_thrust(mix->fraction[i], k);
    }
}
