/* Quetzal's estimator's accelerometer filter: its fastest setting, what a level acceleration lets
 * through, the rate-adaptive time constant, and the tilt a gyro scale error leaves. */
#include "qz_ahrs_test.h"

/* Tumbling at w rad/s about the fixed unit axis u (the body and the earth z-up frame agree at the
 * start), the gyro reading (1 + scale) w: the final inclination error, deg. */
static float tumble(QzAhrs *a, QzVec3 u, float w, float scale, float rate_hz, float seconds)
{
    QzQuat truth = qz_quat_identity();
    QzVec3 wb = qz_vec3_scale(u, w), wg = qz_vec3_scale(u, w * (1.0f + scale));
    for (int k = 0; k < (int)(seconds * rate_hz); k++) {
        if (k > 0) truth = qz_quat_integrate(truth, wb, 1.0f / rate_hz);
        qz_ahrs_update(a, wg, gravity_in_body(truth, kG));
    }
    return inclination_deg(qz_ahrs_quat_zup(a), truth);
}

static QzAhrs make_adaptive(float tau_acc_s, float ref_rad_s, float rate_hz)
{
    QzAhrsSettings s = qz_ahrs_default_settings();
    s.tau_acc_s = tau_acc_s, s.tau_rate_ref_rad_s = ref_rad_s;
    s.bias_tau_motion_s = 0.0f; /* a scale error about a fixed body axis would be learnt as bias */
    QzAhrs a;
    QZ_CHECK(qz_ahrs_init(&a, &s, 1.0f / rate_hz) == QZ_OK);
    return a;
}

static void the_fastest_filter_allowed_keeps_its_inverse_norm_exact(void)
{
    /* tau_acc at its floor of 2 sample periods: the filtered vector jumps by far more than the
     * Newton step tracks, so the update must fall back to the exact 1/|y|. Steps of the vertical
     * specific force (1 g, 3 g, 0.3 g) must neither tilt the estimate nor leave 1/|y| stale. */
    QzAhrsSettings s = qz_ahrs_default_settings();
    s.tau_acc_s = 0.02f;
    QzAhrs a;
    QZ_CHECK(qz_ahrs_init(&a, &s, 0.01f) == QZ_OK);
    QzQuat tilt = qz_quat_from_rotvec(qz_vec3(0.3f, -0.2f, 0.0f));
    const float levels[] = {1.0f, 3.0f, 0.3f, 1.0f};
    for (int j = 0; j < 4; j++) {
        for (int k = 0; k < 50; k++) qz_ahrs_update(&a, qz_vec3(0.0f, 0.0f, 0.0f), gravity_in_body(tilt, levels[j] * kG));
        QZ_CHECK(inclination_deg(qz_ahrs_quat_zup(&a), tilt) < 0.01f);
        QZ_CHECK_NEAR(a.inv_norm * qz_vec3_norm(a.acc_lp_i), 1.0, 1e-5);
    }
}

static void level_acceleration_tilts_the_estimate_only_through_the_filter(void)
{
    /* Level, no rotation, a 2 m/s^2 forward acceleration for 1 s (a quadrotor's dash). An
     * accelerometer-only tilt would be atan(2/9.81) = 11.5 deg. The estimate tilts by no more than
     * the filter's step response after 1 s lets through, r = 1 - e^(-t/tau) (cos(t/tau) + sin(t/tau))
     * (wn = sqrt(2)/tau, zeta = 1/sqrt(2)): 2.5 % at 6 s, 8.8 % at 3 s; and it comes back within
     * 0.2 deg 5 time constants later. */
    QzAhrs a = make(200.0f);
    float tau = a.settings.tau_acc_s, x = 1.0f / tau; /* no rotation: tau is tau_acc_s */
    float r = 1.0f - expf(-x) * (cosf(x) + sinf(x));
    QzQuat level = qz_quat_identity();
    for (int k = 0; k < 200; k++) qz_ahrs_update(&a, qz_vec3(0.0f, 0.0f, 0.0f), qz_vec3(0.0f, 0.0f, kG));
    float worst = 0.0f;
    for (int k = 0; k < 200; k++) {
        qz_ahrs_update(&a, qz_vec3(0.0f, 0.0f, 0.0f), qz_vec3(-2.0f, 0.0f, kG));
        worst = fmaxf(worst, inclination_deg(qz_ahrs_quat_zup(&a), level));
    }
    float bound = atanf(2.0f * r / kG) / kDeg;
    printf("  1 s at 2 m/s^2: tilt error %.3f deg, the filter lets %.3f deg through\n", (double)worst, (double)bound);
    QZ_CHECK(worst < 1.02f * bound + 0.01f); /* 2 %: Euler integration at fs / fc ~ 5000, float32 */
    for (int k = 0; k < (int)(5.0f * tau * 200.0f); k++) {
        qz_ahrs_update(&a, qz_vec3(0.0f, 0.0f, 0.0f), qz_vec3(0.0f, 0.0f, kG));
    }
    QZ_CHECK(inclination_deg(qz_ahrs_quat_zup(&a), level) < 0.2f);
}

static void the_time_constant_follows_the_horizontal_rotation_rate(void)
{
    /* tau = tau_acc (1 + W / ref)^(-1/3) once W has settled (10 tau_acc), for a turn about a
     * horizontal axis; a turn about the vertical moves no gravity and leaves tau_acc. */
    QzAhrs a = make_adaptive(6.0f, 0.2f, 100.0f);
    QZ_CHECK(qz_ahrs_tau_acc(&a) == 6.0f);
    float err = tumble(&a, qz_vec3(0.6f, 0.8f, 0.0f), 3.0f, 0.0f, 100.0f, 60.0f);
    float want = 6.0f * powf(1.0f + 3.0f / 0.2f, -1.0f / 3.0f);
    printf("  3 rad/s about a horizontal axis: tau %.4f s (formula %.4f)\n", (double)qz_ahrs_tau_acc(&a), (double)want);
    QZ_CHECK(fabsf(qz_ahrs_tau_acc(&a) - want) < 2e-3f * want && err < 0.05f);
    QzAhrs b = make_adaptive(6.0f, 0.2f, 100.0f);
    err = tumble(&b, qz_vec3(0.0f, 0.0f, 1.0f), 3.0f, 0.0f, 100.0f, 60.0f);
    QZ_CHECK(fabsf(qz_ahrs_tau_acc(&b) - 6.0f) < 6e-3f && err < 0.05f);
}

static void a_gyro_scale_error_tilts_by_its_drift_times_tau(void)
{
    /* A 0.3 % scale error while tumbling at 200 deg/s turns the quasi-inertial vertical at e w; the
     * Butterworth lags a slow turn by tau in time, so the tilt settles at e w tau: 1.80 deg with
     * tau = 3 s, and 3 (1 + w / ref)^(-1/3) = 1.14 s (0.68 deg) with ref = 0.2 rad/s. */
    float e = 3e-3f, w = 200.0f * kDeg, refs[2] = {0.0f, 0.2f};
    for (int i = 0; i < 2; i++) {
        QzAhrs a = make_adaptive(3.0f, refs[i], 100.0f);
        float err = tumble(&a, qz_vec3(1.0f, 0.0f, 0.0f), w, e, 100.0f, 40.0f);
        float tau = i == 0 ? 3.0f : 3.0f * powf(1.0f + w / refs[i], -1.0f / 3.0f);
        printf("  ref %.1f rad/s: tilt %.3f deg, e w tau = %.3f deg\n", (double)refs[i], (double)err,
               (double)(e * w * tau / kDeg));
        QZ_CHECK_NEAR(err, e * w * tau / kDeg, 0.03 * e * w * tau / kDeg);
    }
}

int main(void)
{
    QZ_RUN(the_fastest_filter_allowed_keeps_its_inverse_norm_exact);
    QZ_RUN(level_acceleration_tilts_the_estimate_only_through_the_filter);
    QZ_RUN(the_time_constant_follows_the_horizontal_rotation_rate);
    QZ_RUN(a_gyro_scale_error_tilts_by_its_drift_times_tau);
    QZ_TEST_EXIT();
}
