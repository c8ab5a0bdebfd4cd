/* Quetzal's estimator in motion, with gravity consistent with the rotation: tracking, unit norms over
 * a long fast run, latency compensation. */
#include "qz_ahrs_test.h"

static void rotation_with_consistent_gravity_is_tracked(void)
{
    /* Turning at 90 deg/s about a skew axis for 20 s; the accelerometer sees gravity turn. */
    QzAhrs a = make(500.0f);
    QzVec3 w = qz_vec3(0.9f, -0.6f, 1.2f);
    w = qz_vec3_scale(qz_vec3_normalized(w), 90.0f * kDeg);
    QzQuat truth = qz_quat_from_rotvec(qz_vec3(0.2f, -0.1f, 0.0f));
    float worst = 0.0f;
    for (int k = 0; k < 20 * 500; k++) {
        if (k > 0) truth = qz_quat_integrate(truth, w, 1.0f / 500.0f);
        qz_ahrs_update(&a, w, gravity_in_body(truth, kG));
        worst = fmaxf(worst, inclination_deg(qz_ahrs_quat_zup(&a), truth));
    }
    printf("  90 deg/s for 20 s: worst inclination error %.4f deg, bias %.4f %.4f %.4f deg/s\n",
           (double)worst, (double)(a.bias.x / kDeg), (double)(a.bias.y / kDeg), (double)(a.bias.z / kDeg));
    QZ_CHECK(worst < 0.05f);
    QZ_CHECK(fabsf(a.bias.x) < 1e-3f && fabsf(a.bias.z) < 1e-3f);
}

static void norms_stay_unit_over_a_long_fast_run(void)
{
    /* The update restores unit norms with first-order factors and tracks 1/|y| by Newton steps
     * (no sqrt per sample): 100 s of a fast, ever-changing rotation at 500 Hz must keep every
     * norm at 1 to float rounding and the inclination exact. */
    QzAhrs a = make(500.0f);
    QzQuat truth = qz_quat_identity();
    float worst = 0.0f, dt = 1.0f / 500.0f;
    for (int k = 0; k < 100 * 500; k++) {
        float t = (float)k * dt;
        QzVec3 w = qz_vec3(8.0f * sinf(1.3f * t), 6.0f * cosf(0.7f * t), 4.0f * sinf(2.1f * t + 0.5f));
        if (k > 0) truth = qz_quat_integrate(truth, w, dt);
        qz_ahrs_update(&a, w, gravity_in_body(truth, kG));
        worst = fmaxf(worst, inclination_deg(qz_ahrs_quat_zup(&a), truth));
    }
    printf("  100 s at up to 500 deg/s: worst inclination error %.4f deg, |q| - 1 = %.1e\n", (double)worst,
           (double)(qz_quat_norm(qz_ahrs_quat(&a)) - 1.0f));
    QZ_CHECK(worst < 0.05f);
    QZ_CHECK_NEAR(qz_quat_norm(a.q_gyr), 1.0, 2e-6);
    QZ_CHECK_NEAR(qz_quat_norm(a.q_inc), 1.0, 2e-6);
    QZ_CHECK_NEAR(qz_quat_norm(qz_ahrs_quat(&a)), 1.0, 2e-6);
    QZ_CHECK_NEAR(a.inv_norm * qz_vec3_norm(a.acc_lp_i), 1.0, 1e-5);
}

static void latency_compensation_predicts_along_the_rate(void)
{
    QzAhrsSettings s = qz_ahrs_default_settings();
    s.latency_s = 0.005f;
    QzAhrs a, b;
    QZ_CHECK(qz_ahrs_init(&a, &s, 0.01f) == QZ_OK);
    b = make(100.0f);
    QzVec3 w = qz_vec3(0.0f, 0.0f, 1.0f); /* yaw at 1 rad/s: the lead is 5 mrad about z */
    for (int k = 0; k < 10; k++) {
        qz_ahrs_update(&a, w, qz_vec3(0.0f, 0.0f, kG));
        qz_ahrs_update(&b, w, qz_vec3(0.0f, 0.0f, kG));
    }
    QzQuat d = qz_quat_mul(qz_quat_conj(qz_ahrs_quat_zup(&b)), qz_ahrs_quat_zup(&a));
    QZ_CHECK_NEAR(2.0f * d.z, 0.005, 1e-5);
}

int main(void)
{
    QZ_RUN(rotation_with_consistent_gravity_is_tracked);
    QZ_RUN(norms_stay_unit_over_a_long_fast_run);
    QZ_RUN(latency_compensation_predicts_along_the_rate);
    QZ_TEST_EXIT();
}
