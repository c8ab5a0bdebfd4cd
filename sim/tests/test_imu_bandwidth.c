/* The IMU's one-pole low-pass (bandwidth_hz) against the continuous one-pole's analytic responses. */
#include <math.h>
#include <string.h>

#include "qz_test.h"
#include "qs_test_imu.h"
#include "qzsim/qs_imu.h"

static const double kPi = 3.14159265358979323846;
static const double kZero[3] = {0.0, 0.0, 0.0};

/* An ideal sensor (unit gain, no errors, no noise), so reading = unit_per_si * filtered input. */
static QsImuParams ideal(double rate_hz, double gyro_hz, double acc_hz)
{
    QsImuParams p = qs_test_imu_params(true, rate_hz);
    p.gyro.bandwidth_hz = gyro_hz;
    p.acc.bandwidth_hz = acc_hz;
    return p;
}

/* The gyro's filtered input, rad/s, for a true rate w on all three axes scaled 1, 2, -3. */
static double gyro_x(QsImu *imu, double w, double dt_s)
{
    const double u[3] = {w, 2.0 * w, -3.0 * w};
    QsImuSample s;
    qs_imu_sample(imu, u, kZero, dt_s, &s);
    const double x = s.gyro_reading[0] / imu->params.gyro.unit_per_si;
    QZ_CHECK_NEAR(s.gyro_reading[1] / imu->params.gyro.unit_per_si, 2.0 * x, 1e-12);
    QZ_CHECK_NEAR(s.gyro_reading[2] / imu->params.gyro.unit_per_si, -3.0 * x, 1e-12);
    return x;
}

static void test_a_ramp_lies_on_the_continuous_response_at_any_rate(void)
{
    /* u = r t from rest: tau y' = u - y gives y = r t - r tau (1 - exp(-t / tau)), a lag that
     * settles at tau = 1/(2 pi f) whatever the sample rate, as a sensor's own filter does. */
    const double f = 50.0, r = 0.7, tau = 1.0 / (2.0 * kPi * f);
    const double rates[3] = {120.0, 400.0, 1000.0}; /* all above 2 f */
    for (int j = 0; j < 3; j++) {
        const double dt = 1.0 / rates[j];
        const QsImuParams p = ideal(rates[j], f, 0.0);
        QsImu imu;
        QZ_CHECK(qs_imu_init(&imu, &p, 1, NULL, 0) == 0);
        (void)gyro_x(&imu, 0.0, 0.0);
        const int n_end = (int)(20.0 * tau / dt) + 1; /* 20 time constants: the transient is gone */
        double y = 0.0;
        for (int n = 1; n <= n_end; n++) {
            const double t = n * dt;
            y = gyro_x(&imu, r * t, dt);
            QZ_CHECK_NEAR(y, r * t + r * tau * expm1(-t / tau), 1e-12);
        }
        QZ_CHECK_NEAR((r * n_end * dt - y) / r, tau, 1e-9);
    }
}

static void test_uneven_steps_still_land_on_the_continuous_response(void)
{
    /* An Euler coefficient 2 pi f dt would depend on how the time is cut; the exact one not. */
    const double f = 20.0, r = -1.3, tau = 1.0 / (2.0 * kPi * f);
    const double steps[6] = {0.001, 0.004, 0.0025, 0.0005, 0.003, 0.002};
    const QsImuParams p = ideal(1000.0, f, 0.0);
    QsImu imu;
    QZ_CHECK(qs_imu_init(&imu, &p, 1, NULL, 0) == 0);
    (void)gyro_x(&imu, 0.0, 0.0);
    double t = 0.0;
    for (int n = 0; n < 6; n++) {
        t += steps[n];
        QZ_CHECK_NEAR(gyro_x(&imu, r * t, steps[n]), r * t + r * tau * expm1(-t / tau), 1e-12);
    }
}

static void test_a_step_between_samples_is_a_ramp_over_that_interval(void)
{
    /* 0 at sample 0, 1 from sample 1 on: linear in between, then held. After the ramp over dt the
     * output is 1 - tau (1 - a) / dt, a = exp(-dt / tau), and from there it decays by a per sample. */
    const double f = 50.0, rate = 400.0, dt = 1.0 / rate, tau = 1.0 / (2.0 * kPi * f);
    const double a = exp(-dt / tau), left = tau * (1.0 - a) / dt;
    const QsImuParams p = ideal(rate, f, 0.0);
    QsImu imu;
    QZ_CHECK(qs_imu_init(&imu, &p, 1, NULL, 0) == 0);
    QZ_CHECK_NEAR(gyro_x(&imu, 0.0, 0.0), 0.0, 0.0);
    for (int n = 1; n <= 60; n++) {
        QZ_CHECK_NEAR(gyro_x(&imu, 1.0, dt), 1.0 - left * pow(a, n - 1), 1e-12);
    }
}

static void test_zero_bandwidth_leaves_the_sensor_bit_for_bit(void)
{
    /* Off, the reading is the input times the gain exactly, however fast the input moves... */
    const QsImuParams p = ideal(400.0, 0.0, 0.0);
    QsImu imu;
    QZ_CHECK(qs_imu_init(&imu, &p, 1, NULL, 0) == 0);
    unsigned rng = 12345u;
    for (int n = 0; n < 200; n++) {
        const double u[3] = {qz_test_uniform(&rng, -5.0f, 5.0f), qz_test_uniform(&rng, -5.0f, 5.0f),
                             qz_test_uniform(&rng, -5.0f, 5.0f)};
        const double f[3] = {qz_test_uniform(&rng, -20.0f, 20.0f), 0.0, 9.8};
        QsImuSample s;
        qs_imu_sample(&imu, u, f, 0.0025, &s);
        for (int i = 0; i < 3; i++) {
            QZ_CHECK(s.gyro_reading[i] == imu.gain[0][i] * u[i]);
            QZ_CHECK(s.acc_reading[i] == imu.gain[1][i] * f[i]);
        }
    }
    /* ...and with every error term and the noise on, a filtered accelerometer leaves the gyro
     * (and the noise stream it shares) exactly as the defaults give it. */
    QsImuParams plain;
    qs_imu_default_params(&plain);
    plain.sample_rate_hz = 400.0;
    QZ_CHECK(plain.gyro.bandwidth_hz == 0.0 && plain.acc.bandwidth_hz == 0.0);
    QsImuParams acc_lp = plain;
    acc_lp.acc.bandwidth_hz = 30.0;
    QsImu a, b;
    QZ_CHECK(qs_imu_init(&a, &plain, 77, NULL, 0) == 0);
    QZ_CHECK(qs_imu_init(&b, &acc_lp, 77, NULL, 0) == 0);
    int same = 0, filtered = 0;
    for (int n = 0; n < 400; n++) {
        const double w[3] = {0.3 * sin(0.05 * n), n % 40 < 20 ? 1.0 : -1.0, 0.1};
        const double f[3] = {n % 10 < 5 ? 2.0 : -2.0, 0.0, -9.8};
        QsImuSample sa, sb;
        qs_imu_sample(&a, w, f, 0.0025, &sa);
        qs_imu_sample(&b, w, f, 0.0025, &sb);
        same += memcmp(sa.gyro_reading, sb.gyro_reading, sizeof sa.gyro_reading) == 0 &&
                memcmp(sa.gyro_counts, sb.gyro_counts, sizeof sa.gyro_counts) == 0;
        filtered += sa.acc_reading[0] != sb.acc_reading[0];
    }
    QZ_CHECK(same == 400);
    QZ_CHECK(filtered > 350); /* the filter does act (not where it has caught up with a level) */
}

static void test_init_resets_the_filter_to_the_next_input(void)
{
    const QsImuParams p = ideal(400.0, 10.0, 10.0);
    QsImu imu;
    QZ_CHECK(qs_imu_init(&imu, &p, 1, NULL, 0) == 0);
    for (int n = 0; n < 5; n++) {
        (void)gyro_x(&imu, n == 0 ? 0.0 : 3.0, 0.0025);
    }
    QZ_CHECK(qs_imu_init(&imu, &p, 1, NULL, 0) == 0);
    QZ_CHECK_NEAR(gyro_x(&imu, -1.5, 0.0025), -1.5, 0.0); /* started at it, whatever dt */
    QZ_CHECK_NEAR(gyro_x(&imu, -1.5, 0.0), -1.5, 0.0);
    const double f[3] = {4.0, -4.0, 9.0};
    QsImuSample s;
    qs_imu_sample(&imu, kZero, f, 0.0, &s); /* no time passed: the filter holds */
    QZ_CHECK(s.acc_reading[0] == 0.0 && s.gyro_reading[0] == -1.5 * imu.gain[0][0]);
}

static void test_init_refuses_a_bandwidth_that_is_not_below_nyquist(void)
{
#define REFUSE(field, value)                                                                     \
    do {                                                                                         \
        QsImuParams p_ = ideal(400.0, 0.0, 0.0);                                                 \
        p_.field = (value);                                                                      \
        QsImu imu_;                                                                              \
        char err[200] = "unchanged";                                                             \
        QZ_CHECK(qs_imu_init(&imu_, &p_, 1, err, sizeof err) == -1);                             \
        QZ_CHECK(strstr(err, #field) != NULL);                                                   \
        QZ_CHECK(strchr(err, '\n') == NULL && strcmp(err, "unchanged") != 0);                    \
    } while (0)
    REFUSE(gyro.bandwidth_hz, -1.0);
    REFUSE(gyro.bandwidth_hz, NAN);
    REFUSE(acc.bandwidth_hz, INFINITY);
    REFUSE(gyro.bandwidth_hz, 200.0); /* exactly Nyquist at 400 Hz */
    REFUSE(acc.bandwidth_hz, 250.0);
#undef REFUSE
    QsImuParams ok = ideal(400.0, 199.9, 0.0);
    QsImu imu;
    QZ_CHECK(qs_imu_init(&imu, &ok, 1, NULL, 0) == 0);
}

int main(void)
{
    QZ_RUN(test_a_ramp_lies_on_the_continuous_response_at_any_rate);
    QZ_RUN(test_uneven_steps_still_land_on_the_continuous_response);
    QZ_RUN(test_a_step_between_samples_is_a_ramp_over_that_interval);
    QZ_RUN(test_zero_bandwidth_leaves_the_sensor_bit_for_bit);
    QZ_RUN(test_init_resets_the_filter_to_the_next_input);
    QZ_RUN(test_init_refuses_a_bandwidth_that_is_not_below_nyquist);
    QZ_TEST_EXIT();
}
