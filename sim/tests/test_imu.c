/* The IMU's deterministic chain: error terms, ADC, the paper's calibration, faults, seeds. */
#include <string.h>
#include <time.h>

#include "qz_test.h"
#include "qs_test_imu.h"
#include "qzsim/qs_imu.h"

static const double kPi = 3.14159265358979323846;
static const double kZero[3] = {0.0, 0.0, 0.0};

static QsImuSample gyro_sample(QsImu *imu, double x, double y, double z)
{
    const double w[3] = {x, y, z};
    QsImuSample s;
    qs_imu_sample(imu, w, kZero, 0.1, &s);
    return s;
}

static void test_adc_maps_a_reading_to_the_nearest_count(void)
{
    const QsImuParams p = qs_test_imu_params(true, 10.0);
    QsImu imu;
    QZ_CHECK(qs_imu_init(&imu, &p, 1, NULL, 0) == 0);
    const double lsb = 3.3 / 1023.0 / 0.002; /* deg/s per count: 1.613 */
    /* Count k is the centre of its step: k*vref/full_scale volts. */
    for (int k = 1; k < 1023; k += 7) {
        const double centre = (k * 3.3 / 1023.0 - 1.35) / 0.002; /* deg/s */
        QsImuSample s = gyro_sample(&imu, centre * kPi / 180.0, 0.0, 0.0);
        QZ_CHECK(s.gyro_counts[0] == k);
        QZ_CHECK_NEAR(s.gyro_si[0] * 180.0 / kPi, centre, 1e-9);
        s = gyro_sample(&imu, (centre + 0.49 * lsb) * kPi / 180.0, 0.0, 0.0);
        QZ_CHECK(s.gyro_counts[0] == k);
        s = gyro_sample(&imu, (centre + 0.51 * lsb) * kPi / 180.0, 0.0, 0.0);
        QZ_CHECK(s.gyro_counts[0] == k + 1);
    }
    /* A fine sweep: monotone, one LSB at a time, and never more than half an LSB off. */
    int prev = -1;
    double worst = 0.0;
    for (double r = -670.0; r < 970.0; r += 0.0371) {
        const QsImuSample s = gyro_sample(&imu, r * kPi / 180.0, 0.0, 0.0);
        const int c = s.gyro_counts[0];
        QZ_CHECK(prev < 0 || c == prev || c == prev + 1);
        prev = c;
        const double e = fabs(s.gyro_si[0] * 180.0 / kPi - r);
        worst = e > worst ? e : worst;
    }
    QZ_CHECK(worst <= 0.5 * lsb + 1e-9);
    QZ_CHECK(worst > 0.49 * lsb);
}

static void test_adc_saturates_at_both_rails_without_wrapping(void)
{
    QsImuParams p = qs_test_imu_params(true, 10.0);
    QsImu imu;
    QZ_CHECK(qs_imu_init(&imu, &p, 1, NULL, 0) == 0);
    const double big[4] = {980.0 * kPi / 180.0, 1e4, 1e300, INFINITY};
    for (int k = 0; k < 4; k++) {
        QsImuSample s = gyro_sample(&imu, big[k], -big[k], 0.0);
        QZ_CHECK(s.gyro_counts[0] == 1023 && s.gyro_counts[1] == 0);
        QZ_CHECK_NEAR(s.gyro_si[0] * 180.0 / kPi, (3.3 - 1.35) / 0.002, 1e-9); /* +975 deg/s */
        QZ_CHECK_NEAR(s.gyro_si[1] * 180.0 / kPi, -1.35 / 0.002, 1e-9);        /* -675 deg/s */
    }
    /* A 16-bit converter: full scale is 65535, and more than that must not wrap to 0. */
    p.gyro.adc_full_scale = 65535;
    QZ_CHECK(qs_imu_init(&imu, &p, 1, NULL, 0) == 0);
    const QsImuSample s = gyro_sample(&imu, 2000.0 * kPi / 180.0, -2000.0 * kPi / 180.0, 0.0);
    QZ_CHECK(s.gyro_counts[0] == 65535 && s.gyro_counts[1] == 0);
}

static void test_error_terms_enter_as_the_header_formula_says(void)
{
    QsImuParams p = qs_test_imu_params(true, 10.0);
    const double sc[3] = {1.1, 0.9, 1.2}, b[3] = {0.5, -1.0, 2.0}, tc[3] = {0.1, -0.2, 0.05};
    const double m[3][3] = {{7.0, 0.01, -0.02}, {0.03, 7.0, 0.04}, {-0.05, 0.06, 7.0}};
    memcpy(p.gyro.misalignment, m, sizeof m); /* the 7s on the diagonal must be ignored */
    memcpy(p.acc.misalignment, m, sizeof m);
    for (int i = 0; i < 3; i++) {
        p.gyro.scale[i] = p.acc.scale[i] = sc[i];
        p.gyro.bias[i] = p.acc.bias[i] = b[i];
        p.gyro.temp_coeff[i] = p.acc.temp_coeff[i] = tc[i];
    }
    p.temperature_c = 35.0;
    QsImu imu;
    QZ_CHECK(qs_imu_init(&imu, &p, 1, NULL, 0) == 0);
    const double w[3] = {0.3, -0.2, 0.5}, f[3] = {1.0, -2.0, -9.0};
    QsImuSample s;
    qs_imu_sample(&imu, w, f, 0.1, &s);
    const double d = 180.0 / kPi;
    /* Written out by hand, axis by axis: scale * (u_i + cross terms) + bias + tc * (T - 25). */
    QZ_CHECK_NEAR(s.gyro_reading[0], 1.1 * d * (0.3 + 0.01 * -0.2 - 0.02 * 0.5) + 0.5 + 1.0, 1e-9);
    QZ_CHECK_NEAR(s.gyro_reading[1], 0.9 * d * (-0.2 + 0.03 * 0.3 + 0.04 * 0.5) - 1.0 - 2.0, 1e-9);
    QZ_CHECK_NEAR(s.gyro_reading[2], 1.2 * d * (0.5 - 0.05 * 0.3 + 0.06 * -0.2) + 2.0 + 0.5, 1e-9);
    QZ_CHECK_NEAR(s.acc_reading[0], 1.1 * (1.0 + 0.01 * -2.0 - 0.02 * -9.0) + 0.5 + 1.0, 1e-12);
    QZ_CHECK_NEAR(s.acc_reading[1], 0.9 * (-2.0 + 0.03 * 1.0 + 0.04 * -9.0) - 1.0 - 2.0, 1e-12);
    QZ_CHECK_NEAR(s.acc_reading[2], 1.2 * (-9.0 - 0.05 * 1.0 + 0.06 * -2.0) + 2.0 + 0.5, 1e-12);
    /* The nominal chain turns counts back into SI to within half an LSB of the reading. */
    for (int i = 0; i < 3; i++) {
        QZ_CHECK_NEAR(s.gyro_si[i] * d, s.gyro_reading[i], 0.5 * 3.3 / 1023.0 / 0.002 + 1e-9);
        QZ_CHECK_NEAR(s.acc_si[i], s.acc_reading[i], 0.5 * 3.3 / 1023.0 / (0.3 / 9.80665) + 1e-9);
    }
    /* Temperature is read live from the params (the runner ramps it). */
    imu.params.temperature_c = 15.0;
    QsImuSample cold;
    qs_imu_sample(&imu, w, f, 0.1, &cold);
    for (int i = 0; i < 3; i++) {
        QZ_CHECK_NEAR(s.gyro_reading[i] - cold.gyro_reading[i], 20.0 * tc[i], 1e-9);
    }
}

/* Least-squares line reading = m * rate + b through n points. */
static void fit_line(const double *x, const double *y, int n, double *m, double *b)
{
    double sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0;
    for (int k = 0; k < n; k++) {
        sx += x[k];
        sy += y[k];
        sxx += x[k] * x[k];
        sxy += x[k] * y[k];
    }
    *m = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    *b = (sy - *m * sx) / n;
}

/* The paper's rate table, 0..50 deg/s in 5 deg/s steps, one axis at a time; each point is the
 * mean of `per_point` samples of the nominal-chain reading in deg/s. */
static void rate_table_fit(QsImu *imu, int axis, int per_point, double *m, double *b)
{
    double x[11], y[11];
    for (int k = 0; k < 11; k++) {
        double w[3] = {0.0, 0.0, 0.0};
        x[k] = 5.0 * k;
        w[axis] = x[k] * kPi / 180.0;
        double sum = 0.0;
        for (int j = 0; j < per_point; j++) {
            QsImuSample s;
            qs_imu_sample(imu, w, kZero, 1.0 / imu->params.sample_rate_hz, &s);
            sum += s.gyro_si[axis] * 180.0 / kPi;
        }
        y[k] = sum / per_point;
    }
    fit_line(x, y, 11, m, b);
}

static void test_default_gyros_reproduce_the_papers_calibration_fits(void)
{
    const double m_paper[3] = {0.64, 0.63, 0.627}, b_paper[3] = {0.273, -0.090, 9.045};
    /* Noise-free: each point is off by at most half an LSB (q = 0.806 deg/s), so with
     * Sxx = 2750 and sum |x - 25| = 150 the slope is within q*150/2750 and the intercept
     * within q + 25 * that. */
    const double q = 0.5 * 3.3 / 1023.0 / 0.002, dm = q * 150.0 / 2750.0, db = q + 25.0 * dm;
    QsImuParams p = qs_test_imu_params(false, 10.0);
    QsImu imu;
    QZ_CHECK(qs_imu_init(&imu, &p, 7, NULL, 0) == 0);
    for (int a = 0; a < 3; a++) {
        double m, b;
        rate_table_fit(&imu, a, 1, &m, &b);
        printf("  noise-free axis %d: reading = %.4f x %+.3f (paper %.3f x %+.3f)\n", a, m, b,
               m_paper[a], b_paper[a]);
        QZ_CHECK_NEAR(m, m_paper[a], dm);
        QZ_CHECK_NEAR(b, b_paper[a], db);
    }
    /* With the default noise at 1 kHz (sd 1.6 deg/s, about one LSB) the ADC is dithered, and
     * 2000 samples per point bring each mean to ~0.035 deg/s of the true reading: over 40 seeds
     * the fits land on the paper's with rms errors <= 0.001 in slope and <= 0.04 deg/s in
     * intercept (the random walk included), so the bounds below are about 5 sigma. */
    qs_imu_default_params(&p);
    p.sample_rate_hz = 1000.0;
    QZ_CHECK(qs_imu_init(&imu, &p, 8, NULL, 0) == 0);
    for (int a = 0; a < 3; a++) {
        double m, b;
        rate_table_fit(&imu, a, 2000, &m, &b);
        printf("  dithered   axis %d: reading = %.4f x %+.3f\n", a, m, b);
        QZ_CHECK_NEAR(m, m_paper[a], 0.005);
        QZ_CHECK_NEAR(b, b_paper[a], 0.2);
    }
}

static void test_at_rest_the_default_accelerometers_read_minus_g_on_z(void)
{
    QsImuParams p;
    qs_imu_default_params(&p);
    QsImu imu;
    QZ_CHECK(qs_imu_init(&imu, &p, 3, NULL, 0) == 0);
    const double f[3] = {0.0, 0.0, -9.80665}; /* at rest, FRD: the specific force points up */
    QsImuSample s;
    qs_imu_sample(&imu, kZero, f, 0.1, &s);
    /* ~1 % scale, 0.2 m/s^2 bias, 0.8 % cross-axis and half an LSB (0.053 m/s^2) at most. */
    QZ_CHECK_NEAR(s.acc_si[2], -9.80665, 0.35);
    QZ_CHECK_NEAR(s.acc_si[0], 0.0, 0.3);
    QZ_CHECK_NEAR(s.acc_si[1], 0.0, 0.3);
}

static void test_same_seed_same_samples_different_seed_different(void)
{
    QsImuParams p;
    qs_imu_default_params(&p);
    p.sample_rate_hz = 1000.0;
    QsImu a, b, c;
    QZ_CHECK(qs_imu_init(&a, &p, 99, NULL, 0) == 0);
    QZ_CHECK(qs_imu_init(&b, &p, 99, NULL, 0) == 0);
    QZ_CHECK(qs_imu_init(&c, &p, 100, NULL, 0) == 0);
    int same = 1, differ = 0;
    for (int k = 0; k < 1000; k++) {
        const double w[3] = {0.1 * sin(k * 0.01), 0.2, -0.3}, f[3] = {0.0, 1.0, -9.8};
        QsImuSample sa, sb, sc;
        qs_imu_sample(&a, w, f, 1e-3, &sa);
        qs_imu_sample(&b, w, f, 1e-3, &sb);
        qs_imu_sample(&c, w, f, 1e-3, &sc);
        for (int i = 0; i < 3; i++) {
            same &= sa.gyro_counts[i] == sb.gyro_counts[i] && sa.acc_counts[i] == sb.acc_counts[i] &&
                    sa.gyro_reading[i] == sb.gyro_reading[i] && sa.acc_reading[i] == sb.acc_reading[i];
            differ += sa.gyro_reading[i] != sc.gyro_reading[i];
        }
    }
    QZ_CHECK(same);
    QZ_CHECK(differ == 3000);
}

static void test_random_walk_does_not_advance_without_time(void)
{
    QsImuParams p;
    qs_imu_default_params(&p);
    QsImu imu;
    QZ_CHECK(qs_imu_init(&imu, &p, 5, NULL, 0) == 0);
    QsImuSample s;
    qs_imu_sample(&imu, kZero, kZero, 1.0, &s);
    const double before = imu.gyro_rw[0], before_acc = imu.acc_rw[2];
    QZ_CHECK(before != 0.0);
    const double bad_dt[4] = {0.0, -1.0, NAN, INFINITY};
    for (int k = 0; k < 4; k++) {
        qs_imu_sample(&imu, kZero, kZero, bad_dt[k], &s);
        QZ_CHECK(imu.gyro_rw[0] == before && imu.acc_rw[2] == before_acc);
    }
}

static void test_timing_of_one_sample(void)
{
    QsImuParams p;
    qs_imu_default_params(&p);
    p.sample_rate_hz = 1000.0;
    QsImu imu;
    QZ_CHECK(qs_imu_init(&imu, &p, 11, NULL, 0) == 0);
    enum { N = 200000 };
    struct timespec t0, t1;
    timespec_get(&t0, TIME_UTC);
    unsigned sink = 0;
    for (int k = 0; k < N; k++) {
        const double w[3] = {1e-4 * k, 0.1, -0.2}, f[3] = {0.1, 0.0, -9.8};
        QsImuSample s;
        qs_imu_sample(&imu, w, f, 1e-3, &s);
        sink += s.gyro_counts[0] + s.acc_counts[2];
    }
    timespec_get(&t1, TIME_UTC);
    const double ns = ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec)) / N;
    printf("  qs_imu_sample: %.1f ns per sample (6 axes, 12 normals; checksum %u)\n", ns, sink % 10u);
}

/* Faults and init validation live in test_imu_faults.c. */
int main(void)
{
    QZ_RUN(test_adc_maps_a_reading_to_the_nearest_count);
    QZ_RUN(test_adc_saturates_at_both_rails_without_wrapping);
    QZ_RUN(test_error_terms_enter_as_the_header_formula_says);
    QZ_RUN(test_default_gyros_reproduce_the_papers_calibration_fits);
    QZ_RUN(test_at_rest_the_default_accelerometers_read_minus_g_on_z);
    QZ_RUN(test_same_seed_same_samples_different_seed_different);
    QZ_RUN(test_random_walk_does_not_advance_without_time);
    QZ_RUN(test_timing_of_one_sample);
    QZ_TEST_EXIT();
}
