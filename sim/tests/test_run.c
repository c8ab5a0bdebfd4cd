/* The lockstep runner: the real firmware tick against the plant, scripted, deterministic. */
#include <string.h>

#include "qz_test.h"
#include "qzsim/qs_run.h"

enum { ROWS = 4096 };

/* Log storage for one run (static: too big for a QEMU-sized stack, and tests are not the core). */
typedef struct {
    double t[ROWS], q[ROWS * 4], q_est[ROWS * 4], motor_w[ROWS * 4], esc_duty[ROWS * 4];
    double table_rate[ROWS], vbat[ROWS], pos[ROWS * 3];
    uint16_t gyro_raw[ROWS * 3];
    uint8_t armed[ROWS];
} Buffers;

static Buffers buf_a, buf_b;

static QsLog log_of(Buffers *b)
{
    QsLog log;
    memset(&log, 0, sizeof log);
    log.capacity = ROWS;
    log.t = b->t;
    log.q = b->q;
    log.q_est = b->q_est;
    log.motor_w = b->motor_w;
    log.esc_duty = b->esc_duty;
    log.table_rate = b->table_rate;
    log.vbat = b->vbat;
    log.pos = b->pos;
    log.gyro_raw = b->gyro_raw;
    log.armed = b->armed;
    return log;
}

static QsScenario scenario(QsMountKind mount, double rate_hz, double duration_s)
{
    QsScenario sc;
    memset(&sc, 0, sizeof sc);
    QsVehicleParams v;
    QsMountParams m;
    qs_vehicle_default_params(&v);
    qs_mount_default_params(&m, mount);
    char err[160];
    QZ_CHECK(qs_plant_init(&sc.plant, &v, &m, 1e-3, err, sizeof err) == 0);
    qs_imu_default_params(&sc.imu);
    sc.seed = 42u;
    sc.firmware = qz_vehicle_default_settings();
    sc.firmware_rate_hz = rate_hz;
    sc.duration_s = duration_s;
    sc.log_rate_hz = rate_hz;
    return sc;
}

static void same_seed_same_run_other_seed_other_noise(void)
{
    QsScenario a = scenario(QS_MOUNT_RATE_TABLE, 100.0, 20.0), b = a;
    QsLog la = log_of(&buf_a), lb = log_of(&buf_b);
    char err[160];
    QZ_CHECK(qs_run(&a, &la, err, sizeof err) == 0);
    QZ_CHECK(qs_run(&b, &lb, err, sizeof err) == 0);
    QZ_CHECK(la.count == 2001u && lb.count == la.count);
    QZ_CHECK(memcmp(buf_a.gyro_raw, buf_b.gyro_raw, la.count * 3 * sizeof(uint16_t)) == 0);
    QZ_CHECK(memcmp(buf_a.q_est, buf_b.q_est, la.count * 4 * sizeof(double)) == 0);
    QsScenario c = scenario(QS_MOUNT_RATE_TABLE, 100.0, 20.0);
    c.seed = 43u;
    QZ_CHECK(qs_run(&c, &lb, err, sizeof err) == 0);
    QZ_CHECK(memcmp(buf_a.gyro_raw, buf_b.gyro_raw, la.count * 3 * sizeof(uint16_t)) != 0);
}

/* Rotation angle between a and b, rad (atan2 form: acos loses small angles). */
static double angle_between(const double *a, const double *b)
{
    /* e = conj(a) * b */
    double w = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
    double x = a[0] * b[1] - a[1] * b[0] - a[2] * b[3] + a[3] * b[2];
    double y = a[0] * b[2] + a[1] * b[3] - a[2] * b[0] - a[3] * b[1];
    double z = a[0] * b[3] - a[1] * b[2] + a[2] * b[1] - a[3] * b[0];
    return 2.0 * atan2(sqrt(x * x + y * y + z * z), fabs(w));
}

/* conj(q0) * q: the rotation since the start, in body axes. */
static void since_start(const double *q0, const double *q, double *out)
{
    double c[4] = {q0[0], -q0[1], -q0[2], -q0[3]};
    out[0] = c[0] * q[0] - c[1] * q[1] - c[2] * q[2] - c[3] * q[3];
    out[1] = c[0] * q[1] + c[1] * q[0] + c[2] * q[3] - c[3] * q[2];
    out[2] = c[0] * q[2] - c[1] * q[3] + c[2] * q[0] + c[3] * q[1];
    out[3] = c[0] * q[3] + c[1] * q[2] - c[2] * q[1] + c[3] * q[0];
}

static void calibrated_firmware_tracks_the_rate_table(void)
{
    /* The paper's procedure in the loop, at 10 Hz: first "set the zero of each sensor" (the
     * table's first 10 s plateau is at rest), then load the fitted scale and that zero, and
     * integrate the table run 0, 5, 10, 15 deg/s over 40 s (300 deg in all). */
    QsScenario rest = scenario(QS_MOUNT_RATE_TABLE, 10.0, 9.0);
    rest.firmware.estimator = QZ_ESTIMATOR_PAPER;
    QsLog log = log_of(&buf_a);
    char err[160];
    QZ_CHECK(qs_run(&rest, &log, err, sizeof err) == 0);
    QzGyroSettings g = rest.firmware.gyro;
    float zero[3] = {0.0f, 0.0f, 0.0f};
    for (size_t i = 0; i < log.count; i++) {
        uint16_t c[3] = {buf_a.gyro_raw[3 * i], buf_a.gyro_raw[3 * i + 1], buf_a.gyro_raw[3 * i + 2]};
        QzGyroSample s = qz_gyro_convert(&g, c);
        zero[0] += s.reading.x / (float)log.count;
        zero[1] += s.reading.y / (float)log.count;
        zero[2] += s.reading.z / (float)log.count;
    }

    QsScenario sc = scenario(QS_MOUNT_RATE_TABLE, 10.0, 40.0);
    sc.firmware.estimator = QZ_ESTIMATOR_PAPER;
    const float m[3] = {0.64f, 0.63f, 0.627f};
    QZ_CHECK(qz_gyro_set_axis_calibration(&sc.firmware.gyro, m, zero) == QZ_OK);
    log = log_of(&buf_a);
    QZ_CHECK(qs_run(&sc, &log, err, sizeof err) == 0);
    double worst = 0.0, turned = 0.0;
    for (size_t i = 0; i < log.count; i++) {
        double rel[4];
        since_start(&buf_a.q[0], &buf_a.q[4 * i], rel);
        worst = fmax(worst, angle_between(rel, &buf_a.q_est[4 * i]));
        turned += i > 0 ? buf_a.table_rate[i] * 0.1 : 0.0;
    }
    printf("  zero %.2f %.2f %.2f deg/s; table turned %.1f deg, worst attitude error %.2f deg\n",
           (double)zero[0], (double)zero[1], (double)zero[2], turned * 57.2958, worst * 57.2958);
    QZ_CHECK_NEAR(turned * 57.2958, 300.0, 10.0);
    /* A count is 1.6 deg/s of reading: each 5 deg/s step is two counts (0.8 % scale error over
     * 300 deg) plus the rounding of the zero: a few degrees. */
    QZ_CHECK(worst < 8.0 / 57.2958);
}

static void esc_gets_the_firmware_pulse_at_its_frame(void)
{
    /* Open loop on the stand: arm at 1 s, speed command 0.5 at 2 s; the 50 Hz ESC latches the new
     * pulse within 20 ms and the motors spin up. */
    QsScenario sc = scenario(QS_MOUNT_GIMBAL, 1000.0, 3.0);
    /* This is about the ESC frame, not arming: the estimator needs 6 s to converge, so the two
     * checks that wait for it are left out (test_vehicle.c tests them). */
    sc.firmware.supervisor.arm_checks &= ~((1u << QZ_CHECK_GYRO_CALIBRATED) | (1u << QZ_CHECK_ESTIMATOR));
    QsCommand cmds[2] = {{1.0, QS_CMD_ARM, 0, {1.0, 0.0, 0.0}, 0.0},
                         {2.0, QS_CMD_THROTTLE, 0, {0.5, 0.0, 0.0}, 0.0}};
    sc.commands = cmds;
    sc.n_commands = 2;
    QsLog log = log_of(&buf_a);
    char err[160];
    QZ_CHECK(qs_run(&sc, &log, err, sizeof err) == 0);
    QZ_CHECK(buf_a.armed[999] == 0 && buf_a.armed[1001] == 1);
    QZ_CHECK_NEAR(buf_a.esc_duty[4 * 500 + 0], 5.0, 1e-6);  /* disarmed: stop pulse */
    QZ_CHECK_NEAR(buf_a.esc_duty[4 * 1500 + 0], 5.4, 1e-4); /* armed idle: motor 1's minimum */
    QZ_CHECK_NEAR(buf_a.esc_duty[4 * 2030 + 3], 6.0 + 0.5 * (7.6 - 6.0), 1e-4);
    QZ_CHECK(buf_a.motor_w[4 * 2900 + 1] > buf_a.motor_w[4 * 1900 + 1] + 50.0);
}

static void bad_scenarios_are_refused_with_a_reason(void)
{
    QsScenario sc = scenario(QS_MOUNT_FREE, 100.0, 1.0);
    QsCommand cmds[2] = {{0.5, QS_CMD_ARM, 0, {1.0, 0.0, 0.0}, 0.0},
                         {0.2, QS_CMD_THROTTLE, 0, {0.5, 0.0, 0.0}, 0.0}};
    sc.commands = cmds;
    sc.n_commands = 2;
    QsLog log = log_of(&buf_a);
    char err[160] = "";
    QZ_CHECK(qs_run(&sc, &log, err, sizeof err) == -1);
    QZ_CHECK(strstr(err, "ascending") != NULL);
    sc.n_commands = 0;
    log.capacity = 10;
    QZ_CHECK(qs_run(&sc, &log, err, sizeof err) == -1);
    QZ_CHECK(strstr(err, "rows") != NULL);
    log.capacity = ROWS;
    sc.firmware.esc.rate_hz = 0.0f;
    QZ_CHECK(qs_run(&sc, &log, err, sizeof err) == -1);
    QZ_CHECK(strstr(err, "firmware") != NULL);
}

int main(void)
{
    QZ_RUN(same_seed_same_run_other_seed_other_noise);
    QZ_RUN(calibrated_firmware_tracks_the_rate_table);
    QZ_RUN(esc_gets_the_firmware_pulse_at_its_frame);
    QZ_RUN(bad_scenarios_are_refused_with_a_reason);
    QZ_TEST_EXIT();
}
