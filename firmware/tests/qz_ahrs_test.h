/* Estimator-test helpers shared by test_ahrs_*.c: gravity for an attitude, the inclination between
 * two attitudes, an estimator at a rate. */
#ifndef QZ_AHRS_TEST_H
#define QZ_AHRS_TEST_H

#include "qz_test.h"
#include "quetzal/qz_ahrs.h"

static const float kG = 9.80665f;
static const float kDeg = 0.0174532925f;

/* Specific force in body axes for a body-to-earth(z up) attitude q at rest: R^T (0, 0, g). */
static inline QzVec3 gravity_in_body(QzQuat q, float g) { return qz_quat_rotate(qz_quat_conj(q), qz_vec3(0.0f, 0.0f, g)); }

/* Inclination error between two body-to-earth(z up) attitudes: the angle between their body-frame verticals. */
static inline float inclination_deg(QzQuat a, QzQuat b)
{
    QzVec3 ua = qz_quat_rotate(qz_quat_conj(a), qz_vec3(0.0f, 0.0f, 1.0f));
    QzVec3 ub = qz_quat_rotate(qz_quat_conj(b), qz_vec3(0.0f, 0.0f, 1.0f));
    return atan2f(qz_vec3_norm(qz_vec3_cross(ua, ub)), qz_vec3_dot(ua, ub)) / kDeg;
}

static inline QzAhrs make_tuned(QzAhrsSettings s, float rate_hz)
{
    QzAhrs a;
    QZ_CHECK(qz_ahrs_init(&a, &s, 1.0f / rate_hz) == QZ_OK);
    return a;
}

static inline QzAhrs make(float rate_hz) { return make_tuned(qz_ahrs_default_settings(), rate_hz); }

#endif
