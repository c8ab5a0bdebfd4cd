/* Quetzal's estimator on synthetic motions with known truth: bias, convergence, disturbances. */
#include "qz_test.h"
#include "quetzal/qz_ahrs.h"
#include "quetzal/qz_euler.h"

static const float kG = 9.80665f;
static const float kDeg = 0.0174532925f;

/* Specific force in body axes for a body-to-earth(z up) attitude q at rest: R^T (0, 0, g). */
static QzVec3 gravity_in_body(QzQuat q, float g) { return qz_quat_rotate(qz_quat_conj(q), qz_vec3(0.0f, 0.0f, g)); }

/* Inclination error between two body-to-earth(z up) attitudes: the angle between their body-frame verticals. */
static float inclination_deg(QzQuat a, QzQuat b)
{
    QzVec3 ua = qz_quat_rotate(qz_quat_conj(a), qz_vec3(0.0f, 0.0f, 1.0f));
    QzVec3 ub = qz_quat_rotate(qz_quat_conj(b), qz_vec3(0.0f, 0.0f, 1.0f));
    return atan2f(qz_vec3_norm(qz_vec3_cross(ua, ub)), qz_vec3_dot(ua, ub)) / kDeg;
}

static QzAhrs make_tuned(QzAhrsSettings s, float rate_hz)
{
    QzAhrs a;
    QZ_CHECK(qz_ahrs_init(&a, &s, 1.0f / rate_hz) == QZ_OK);
    return a;
}

static QzAhrs make(float rate_hz) { return make_tuned(qz_ahrs_default_settings(), rate_hz); }

/* The general tune (the default) and the vehicle's: what a vehicle relies on is checked with both. */
static QzAhrsSettings tune(int i) { return i == 0 ? qz_ahrs_default_settings() : qz_ahrs_flight_settings(); }
static const char *const kTuneName[2] = {"general", "flight"};

static void gyro_bias_at_rest_is_found_within_30_s(void)
{
    /* A level sensor at rest with a 1 deg/s bias on every axis and white noise (0.1 deg/s rms). */
    for (int i = 0; i < 2; i++) {
        QzAhrs a = make_tuned(tune(i), 200.0f);
        unsigned seed = 1u;
        QzVec3 bias = qz_vec3(1.0f * kDeg, -1.0f * kDeg, 1.0f * kDeg);
        for (int k = 0; k < 30 * 200; k++) {
            QzVec3 n = qz_vec3(qz_test_uniform(&seed, -1.7e-3f, 1.7e-3f), qz_test_uniform(&seed, -1.7e-3f, 1.7e-3f),
                               qz_test_uniform(&seed, -1.7e-3f, 1.7e-3f));
            qz_ahrs_update(&a, qz_vec3_add(bias, n), qz_vec3(0.01f, -0.02f, kG));
        }
        QZ_CHECK(qz_ahrs_at_rest(&a));
        QZ_CHECK_NEAR(a.bias.x / kDeg, 1.0, 0.05);
        QZ_CHECK_NEAR(a.bias.y / kDeg, -1.0, 0.05);
        QZ_CHECK_NEAR(a.bias.z / kDeg, 1.0, 0.05);
        QZ_CHECK(qz_ahrs_converged(&a));
    }
}

static void first_sample_fixes_the_inclination_and_a_wrong_start_converges(void)
{
    for (int i = 0; i < 2; i++) {
        /* Tilted 60 deg about x: the first sample alone gives the inclination. */
        QzQuat truth = qz_quat_from_rotvec(qz_vec3(60.0f * kDeg, 0.0f, 0.0f));
        QzAhrs a = make_tuned(tune(i), 100.0f);
        int tau_n = (int)(a.settings.tau_acc_s * 100.0f); /* no rotation: tau is tau_acc_s */
        qz_ahrs_update(&a, qz_vec3(0.0f, 0.0f, 0.0f), gravity_in_body(truth, kG));
        QZ_CHECK(inclination_deg(qz_ahrs_quat_zup(&a), truth) < 0.01f);
        /* Now the body is really at 120 deg from that (the gyro never saw it turn): the estimate
         * converges with the filter's time constant, from any tilt, also through upside down; and it
         * counts as converged (the vehicle arms) after 2 tau_acc of fixes, not before. */
        QzQuat other = qz_quat_from_rotvec(qz_vec3(0.0f, 120.0f * kDeg, 30.0f * kDeg));
        QzVec3 f = gravity_in_body(other, kG);
        float err_1tau = 0.0f;
        for (int k = 1; k <= 5 * tau_n; k++) {
            qz_ahrs_update(&a, qz_vec3(0.0f, 0.0f, 0.0f), f);
            if (k == tau_n) err_1tau = inclination_deg(qz_ahrs_quat_zup(&a), other);
            if (k == 2 * tau_n - 2) QZ_CHECK(!qz_ahrs_converged(&a));
            if (k == 2 * tau_n + 1) QZ_CHECK(qz_ahrs_converged(&a));
        }
        float err_5tau = inclination_deg(qz_ahrs_quat_zup(&a), other);
        printf("  wrong start, %s tune: %.1f deg after 1 tau, %.3f deg after 5 tau\n", kTuneName[i],
               (double)err_1tau, (double)err_5tau);
        /* The Butterworth's envelope decays as exp(-t / tau): 120 deg * exp(-5) = 0.8 deg. */
        QZ_CHECK(err_1tau < 100.0f);
        QZ_CHECK(err_5tau < 1.0f);
    }
}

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

static void a_level_vehicle_starts_level_at_heading_zero_in_ned(void)
{
    /* FRD body at rest, pitched up 20 deg and rolled right 10 deg: f = g (sin th, -sin ph cos th, -cos ph cos th). */
    float th = 20.0f * kDeg, ph = 10.0f * kDeg;
    QzVec3 f = qz_vec3(kG * sinf(th), -kG * sinf(ph) * cosf(th), -kG * cosf(ph) * cosf(th));
    QzAhrs a = make(100.0f);
    qz_ahrs_update(&a, qz_vec3(0.0f, 0.0f, 0.0f), f);
    QzEuler e = qz_quat_to_euler(qz_ahrs_quat(&a));
    QZ_CHECK_NEAR(e.psi, 0.0, 1e-5);
    QZ_CHECK_NEAR(e.theta, th, 1e-5);
    QZ_CHECK_NEAR(e.phi, ph, 1e-5);
    /* Upside down works too (no special case): roll 180 deg. */
    QzAhrs b = make(100.0f);
    qz_ahrs_update(&b, qz_vec3(0.0f, 0.0f, 0.0f), qz_vec3(0.0f, 0.0f, kG));
    QzEuler u = qz_quat_to_euler(qz_ahrs_quat(&b));
    QZ_CHECK_NEAR(fabsf(u.phi), 3.14159265, 1e-5);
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
    QZ_RUN(gyro_bias_at_rest_is_found_within_30_s);
    QZ_RUN(first_sample_fixes_the_inclination_and_a_wrong_start_converges);
    QZ_RUN(rotation_with_consistent_gravity_is_tracked);
    QZ_RUN(norms_stay_unit_over_a_long_fast_run);
    QZ_RUN(the_fastest_filter_allowed_keeps_its_inverse_norm_exact);
    QZ_RUN(level_acceleration_tilts_the_estimate_only_through_the_filter);
    QZ_RUN(the_time_constant_follows_the_horizontal_rotation_rate);
    QZ_RUN(a_gyro_scale_error_tilts_by_its_drift_times_tau);
    QZ_RUN(bad_samples_are_rejected_and_the_state_stays_finite);
    QZ_RUN(latency_compensation_predicts_along_the_rate);
    QZ_RUN(a_level_vehicle_starts_level_at_heading_zero_in_ned);
    QZ_RUN(settings_are_checked_and_reset_forgets);
    QZ_TEST_EXIT();
}
