/* Quetzal's estimator against bad input: rejected samples leave a finite state, bad settings are
 * refused, and reset forgets. */
#include "qz_ahrs_test.h"

static void bad_samples_are_rejected_and_the_state_stays_finite(void)
{
    QzAhrs a = make(100.0f);
    for (int k = 0; k < 100; k++) qz_ahrs_update(&a, qz_vec3(0.0f, 0.0f, 0.0f), qz_vec3(0.0f, 0.0f, kG));
    QzQuat before = qz_ahrs_quat_zup(&a);
    qz_ahrs_update(&a, qz_vec3(NAN, 0.0f, 0.0f), qz_vec3(0.0f, 0.0f, kG));
    QZ_CHECK(a.flags & QZ_AHRS_REJECT_GYRO);
    qz_ahrs_update(&a, qz_vec3(40.0f, 0.0f, 0.0f), qz_vec3(0.0f, 0.0f, kG)); /* saturated */
    QZ_CHECK(a.flags & QZ_AHRS_REJECT_GYRO);
    qz_ahrs_update(&a, qz_vec3(0.0f, 0.0f, 0.0f), qz_vec3(NAN, 0.0f, 0.0f));
    QZ_CHECK(a.flags & QZ_AHRS_REJECT_ACC);
    qz_ahrs_update(&a, qz_vec3(0.0f, 0.0f, 0.0f), qz_vec3(0.0f, 0.0f, 0.0f));
    QZ_CHECK(a.flags & QZ_AHRS_REJECT_ACC);
    qz_ahrs_update(&a, qz_vec3(0.0f, 0.0f, 0.0f), qz_vec3(0.0f, 0.0f, 200.0f)); /* beyond 16 g: saturated */
    QZ_CHECK(a.flags & QZ_AHRS_REJECT_ACC);
    qz_ahrs_update(&a, qz_vec3(INFINITY, 0.0f, 0.0f), qz_vec3(INFINITY, 0.0f, 0.0f));
    QzQuat after = qz_ahrs_quat_zup(&a);
    QZ_CHECK(isfinite(after.w) && isfinite(after.x) && qz_vec3_is_finite(a.bias));
    QZ_CHECK(inclination_deg(before, after) < 1e-3f);
    QZ_CHECK(qz_vec3_is_finite(a.acc_lp_i));
}

static void settings_are_checked_and_reset_forgets(void)
{
    QzAhrsSettings s = qz_ahrs_default_settings();
    QzAhrs a = make(100.0f);
    s.tau_acc_s = 0.0f;
    QZ_CHECK(qz_ahrs_init(&a, &s, 0.01f) == QZ_ERR_ARG);
    s = qz_ahrs_default_settings();
    s.rest_time_s = NAN;
    QZ_CHECK(qz_ahrs_init(&a, &s, 0.01f) == QZ_ERR_ARG);
    s = qz_ahrs_default_settings();
    s.tau_rate_ref_rad_s = -0.1f;
    QZ_CHECK(qz_ahrs_init(&a, &s, 0.01f) == QZ_ERR_ARG);
    s.tau_rate_ref_rad_s = INFINITY;
    QZ_CHECK(qz_ahrs_init(&a, &s, 0.01f) == QZ_ERR_ARG);
    s = qz_ahrs_default_settings();
    QZ_CHECK(qz_ahrs_init(&a, &s, 0.0f) == QZ_ERR_ARG && qz_ahrs_init(&a, &s, 2.0f) == QZ_ERR_ARG);
    QZ_CHECK(a.dt_s == 0.01f); /* untouched by the refusals */
    for (int k = 0; k < 400; k++) qz_ahrs_update(&a, qz_vec3(0.01f, 0.0f, 0.0f), qz_vec3(0.0f, 0.0f, kG));
    QZ_CHECK(a.bias.x > 0.0f);
    qz_ahrs_reset(&a);
    QZ_CHECK(!a.initialised && a.bias.x == 0.0f && !qz_ahrs_converged(&a));
    QzQuat q = qz_ahrs_quat(&a); /* NED of the identity z-up attitude: half a turn, still unit */
    QZ_CHECK_NEAR(qz_quat_norm(q), 1.0, 1e-6);
}

int main(void)
{
    QZ_RUN(bad_samples_are_rejected_and_the_state_stays_finite);
    QZ_RUN(settings_are_checked_and_reset_forgets);
    QZ_TEST_EXIT();
}
