/* Quetzal's estimator at rest: the gyro bias found, the first sample's inclination, convergence from a
 * wrong start, and a level vehicle in NED. */
#include "qz_ahrs_test.h"
#include "quetzal/qz_euler.h"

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

int main(void)
{
    QZ_RUN(gyro_bias_at_rest_is_found_within_30_s);
    QZ_RUN(first_sample_fixes_the_inclination_and_a_wrong_start_converges);
    QZ_RUN(a_level_vehicle_starts_level_at_heading_zero_in_ned);
    QZ_TEST_EXIT();
}
