/* 3-2-1 Euler kinematics (see qz_euler.h and docs/conventions.md). */
#include "quetzal/qz_euler.h"
#include "quetzal/qz_units.h"

#include <math.h>

/* |cos(theta)| below this is treated as the gimbal-lock singularity of (1.9): 0.057 deg from +-90 deg. */
static const float kSingularCos = 1e-3f;

QzMat3 qz_euler_dcm(QzEuler e)
{
    float cps = cosf(e.psi), sps = sinf(e.psi);
    float cth = cosf(e.theta), sth = sinf(e.theta);
    float cph = cosf(e.phi), sph = sinf(e.phi);
    /* Rphi * Rtheta * Rpsi multiplied out; the paper's printed (1.5) has phi and psi exchanged. */
    QzMat3 c = {{
        {cth * cps, cth * sps, -sth},
        {sph * sth * cps - cph * sps, sph * sth * sps + cph * cps, sph * cth},
        {cph * sth * cps + sph * sps, cph * sth * sps - sph * cps, cph * cth},
    }};
    return c;
}

QzMat3 qz_euler_rate_to_body_matrix(QzEuler e)
{
    float cth = cosf(e.theta), sth = sinf(e.theta);
    float cph = cosf(e.phi), sph = sinf(e.phi);
    QzMat3 b = {{
        {-sth, 0.0f, 1.0f},
        {cth * sph, cph, 0.0f},
        {cth * cph, -sph, 0.0f},
    }};
    return b;
}

QzStatus qz_euler_body_to_rate_matrix(QzEuler e, QzMat3 *out)
{
    float cth = cosf(e.theta), sth = sinf(e.theta);
    if (!(fabsf(cth) >= kSingularCos)) { /* also catches NaN */
        return QZ_ERR_SINGULAR;
    }
    float cph = cosf(e.phi), sph = sinf(e.phi);
    float sec = 1.0f / cth, tth = sth / cth;
    QzMat3 b = {{
        {0.0f, sph * sec, cph * sec},
        {0.0f, cph, -sph},
        {1.0f, tth * sph, tth * cph},
    }};
    *out = b;
    return QZ_OK;
}

QzStatus qz_euler_rates(QzEuler e, QzVec3 omega_body, QzVec3 *euler_rates_out)
{
    QzMat3 b;
    QzStatus status = qz_euler_body_to_rate_matrix(e, &b);
    if (status != QZ_OK) {
        return status;
    }
    *euler_rates_out = qz_mat3_mul_vec3(b, omega_body);
    return QZ_OK;
}

QzVec3 qz_euler_body_rates(QzEuler e, QzVec3 euler_rates)
{
    return qz_mat3_mul_vec3(qz_euler_rate_to_body_matrix(e), euler_rates);
}

QzQuat qz_euler_to_quat(QzEuler e)
{
    float cps = cosf(0.5f * e.psi), sps = sinf(0.5f * e.psi);
    float cth = cosf(0.5f * e.theta), sth = sinf(0.5f * e.theta);
    float cph = cosf(0.5f * e.phi), sph = sinf(0.5f * e.phi);
    /* qz(psi) * qy(theta) * qx(phi), multiplied out. */
    QzQuat q = {
        cps * cth * cph + sps * sth * sph,
        cps * cth * sph - sps * sth * cph,
        cps * sth * cph + sps * cth * sph,
        sps * cth * cph - cps * sth * sph,
    };
    return q;
}

QzEuler qz_quat_to_euler(QzQuat q)
{
    QzEuler e;
    if (!(isfinite(q.w) && isfinite(q.x) && isfinite(q.y) && isfinite(q.z)) || qz_quat_norm(q) == 0.0f) {
        /* No attitude in, none out: identity angles here would hide a fault upstream. */
        e.psi = e.theta = e.phi = NAN;
        return e;
    }
    q = qz_quat_normalized(q);
    /* -sin(theta) is the (2,0) element of the body-to-world matrix. */
    float s = 2.0f * (q.w * q.y - q.x * q.z);
    if (s >= 1.0f - 1e-7f || s <= -1.0f + 1e-7f) {
        /* Gimbal lock: only psi -/+ phi is defined; put it all in psi. */
        float sign = s > 0.0f ? 1.0f : -1.0f;
        e.theta = sign * 0.5f * QZ_PI;
        e.phi = 0.0f;
        e.psi = qz_wrap_pi(-2.0f * sign * atan2f(q.x, q.w));
        return e;
    }
    e.theta = asinf(s);
    e.psi = atan2f(2.0f * (q.w * q.z + q.x * q.y), 1.0f - 2.0f * (q.y * q.y + q.z * q.z));
    e.phi = atan2f(2.0f * (q.w * q.x + q.y * q.z), 1.0f - 2.0f * (q.x * q.x + q.y * q.y));
    return e;
}

float qz_wrap_pi(float angle)
{
    if (!isfinite(angle)) {
        return angle;
    }
    float shifted = angle + QZ_PI;
    if (shifted > 0.0f && shifted < 2.0f * QZ_PI) {
        /* What fmodf returns for it, and nearly every angle takes this path: skip the call. */
        return shifted - QZ_PI;
    }
    float wrapped = fmodf(shifted, 2.0f * QZ_PI);
    if (wrapped <= 0.0f) {
        wrapped += 2.0f * QZ_PI;
    }
    return wrapped - QZ_PI;
}
