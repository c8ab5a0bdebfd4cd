/* The paper's RK4 Euler-angle integrator (see qz_paper_attitude.h). */
#include "quetzal/qz_paper_attitude.h"
#include "quetzal/qz_units.h"

#include <math.h>

/* Bounds on the substep count: a tiny step_s against a long dt must not loop for ever. */
static const float kMaxSubsteps = 10000.0f;

static bool euler_is_finite(QzEuler e) { return isfinite(e.psi) && isfinite(e.theta) && isfinite(e.phi); }

static QzEuler euler_add_scaled(QzEuler e, QzVec3 rate, float h)
{
    QzEuler r = {e.psi + rate.x * h, e.theta + rate.y * h, e.phi + rate.z * h};
    return r;
}

/* Rate at fraction s in [0, 1] of the interval from the previous sample a to the current b. */
static QzVec3 interpolate(QzVec3 a, QzVec3 b, float s)
{
    return qz_vec3_add(a, qz_vec3_scale(qz_vec3_sub(b, a), s));
}

/* One classical RK4 step of (1.9) from e over h, body rates w0 (start), wm (middle), w1 (end). */
static QzStatus rk4_step(QzEuler e, QzVec3 w0, QzVec3 wm, QzVec3 w1, float h, QzEuler *out)
{
    QzVec3 k1, k2, k3, k4;
    if (qz_euler_rates(e, w0, &k1) != QZ_OK ||
        qz_euler_rates(euler_add_scaled(e, k1, 0.5f * h), wm, &k2) != QZ_OK ||
        qz_euler_rates(euler_add_scaled(e, k2, 0.5f * h), wm, &k3) != QZ_OK ||
        qz_euler_rates(euler_add_scaled(e, k3, h), w1, &k4) != QZ_OK) {
        return QZ_ERR_SINGULAR;
    }
    QzVec3 slope = qz_vec3_scale(
        qz_vec3_add(qz_vec3_add(k1, k4), qz_vec3_scale(qz_vec3_add(k2, k3), 2.0f)), 1.0f / 6.0f);
    QzEuler next = euler_add_scaled(e, slope, h);
    if (!euler_is_finite(next) || !(fabsf(next.theta) <= 0.5f * QZ_PI)) {
        /* Stepping past +-90 deg pitch leaves the 3-2-1 chart: treat it as the singularity. */
        return QZ_ERR_SINGULAR;
    }
    /* Keep psi and phi in (-pi, pi] so long runs do not lose float resolution. */
    next.psi = qz_wrap_pi(next.psi);
    next.phi = qz_wrap_pi(next.phi);
    *out = next;
    return QZ_OK;
}

QzPaperAttitudeSettings qz_paper_attitude_default_settings(void)
{
    QzPaperAttitudeSettings s = {0.1f, QZ_RK4_HOLD, 1.0f};
    return s;
}

QzStatus qz_paper_attitude_check_settings(const QzPaperAttitudeSettings *s)
{
    if (!(s->step_s >= QZ_RK4_STEP_MIN_S && s->step_s <= QZ_RK4_STEP_MAX_S)) {
        return QZ_ERR_ARG;
    }
    if (s->rates != QZ_RK4_HOLD && s->rates != QZ_RK4_LINEAR) {
        return QZ_ERR_ARG;
    }
    if (!(s->max_dt_s >= QZ_RK4_MAX_DT_MIN_S && s->max_dt_s <= QZ_RK4_MAX_DT_MAX_S) ||
        s->max_dt_s / s->step_s > kMaxSubsteps) {
        return QZ_ERR_ARG;
    }
    return QZ_OK;
}

QzStatus qz_paper_attitude_init(QzPaperAttitude *att, const QzPaperAttitudeSettings *settings,
                                QzEuler initial)
{
    if (qz_paper_attitude_check_settings(settings) != QZ_OK || !euler_is_finite(initial) ||
        !(fabsf(initial.theta) < 0.5f * QZ_PI)) {
        return QZ_ERR_ARG;
    }
    att->settings = *settings;
    qz_paper_attitude_reset(att, initial);
    return QZ_OK;
}

void qz_paper_attitude_reset(QzPaperAttitude *att, QzEuler initial)
{
    att->euler = initial;
    att->last_rate = qz_vec3(0.0f, 0.0f, 0.0f);
    att->has_last_rate = false;
    att->singular = false;
}

QzStatus qz_paper_attitude_update(QzPaperAttitude *att, QzVec3 omega, float dt)
{
    if (!qz_vec3_is_finite(omega)) {
        return QZ_ERR_ARG;
    }
    if (!(dt > 0.0f && dt <= att->settings.max_dt_s)) {
        return QZ_ERR_TIME;
    }
    QzVec3 start = omega;
    if (att->settings.rates == QZ_RK4_LINEAR && att->has_last_rate) {
        start = att->last_rate;
    }
    float steps = ceilf(dt / att->settings.step_s - 1e-4f); /* tolerance: dt == h must give one step */
    if (steps < 1.0f) {
        steps = 1.0f;
    }
    int n = (int)steps;
    float h = dt / steps;
    QzEuler e = att->euler;
    for (int i = 0; i < n; i++) {
        float s0 = (float)i / steps;
        float s1 = (float)(i + 1) / steps;
        QzVec3 w0 = interpolate(start, omega, s0);
        QzVec3 wm = interpolate(start, omega, 0.5f * (s0 + s1));
        QzVec3 w1 = interpolate(start, omega, s1);
        if (rk4_step(e, w0, wm, w1, h, &e) != QZ_OK) {
            att->singular = true;
            return QZ_ERR_SINGULAR;
        }
    }
    att->euler = e;
    att->last_rate = omega;
    att->has_last_rate = true;
    att->singular = false;
    return QZ_OK;
}

QzQuat qz_paper_attitude_quat(const QzPaperAttitude *att) { return qz_euler_to_quat(att->euler); }
