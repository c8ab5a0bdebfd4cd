/* Board level: a sensor board mounted rolled and pitched on a level airframe, measured at rest and
 * taken out of both sensors (qz_vehicle_level_offsets, level_rad). */
#include "qz_vehicle_test.h"

#define DEG (3.14159265358979 / 180.0)
#define G 9.80665

/* The board's tilt on the level airframe: 2 deg of roll, 1 of pitch. */
static const double kRoll = 2.0 * DEG, kPitch = 1.0 * DEG;

/* Half an accelerometer count in m/s^2: the most the ADC's rounding moves one axis. */
static const double kHalfCount = 0.5 * 3.3 / 1023.0 / (0.3 / G);

/* Specific force at rest in the axes of a board at roll phi, pitch theta (3-2-1, no yaw): the
 * third column of R_phi R_theta times -g, written out. */
static void board_force(double phi, double theta, double f[3])
{
    f[0] = G * sin(theta);
    f[1] = -G * sin(phi) * cos(theta);
    f[2] = -G * cos(phi) * cos(theta);
}

/* Inputs of the tilted board at rest (exact gyro counts: the estimator's bias at rest is then
 * a constant it learns, and nothing else moves the estimate). */
static QzVehicleInputs tilted(void)
{
    double f[3];
    board_force(kRoll, kPitch, f);
    QzVehicleInputs in = at_rest(0u);
    for (int i = 0; i < 3; i++) {
        in.acc_counts[i] = acc_counts((float)f[i]);
    }
    return in;
}

/* 60 s still: the estimator starts from the first accelerometer sample, and the zero-rate counts'
 * 0.8 deg/s bias swings it by about a degree until the rest bias estimate has removed it (3 s time
 * constant); after 20 time constants nothing of that is left. */
static void settle(QzVehicle *v, QzVehicleInputs *in, QzVehicleOutputs *out)
{
    for (int k = 0; k < 600; k++) {
        qz_step(v, in, out);
        in->time_us += 100000u;
    }
}

/* The decoded counts' own tilt (the default chain: 1.65 V at 0, 0.3 V per g). */
static void counts_tilt(const QzVehicleInputs *in, double *phi, double *theta)
{
    double f[3];
    for (int i = 0; i < 3; i++) {
        f[i] = ((double)in->acc_counts[i] * 3.3 / 1023.0 - 1.65) / (0.3 / G);
    }
    *phi = atan2(-f[1], -f[2]);
    *theta = atan2(f[0], hypot(f[1], f[2]));
}

static void offsets_are_the_board_tilt_and_leave_the_estimate_level(void)
{
    QzVehicleSettings s = paper_rate();
    QzVehicle v;
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_OK);
    QzVehicleInputs in = tilted();
    QzVehicleOutputs out;
    settle(&v, &in, &out);
    QZ_CHECK(out.estimate.converged && out.estimate.at_rest);
    float off[2] = {NAN, NAN};
    QZ_CHECK(qz_vehicle_level_offsets(&v, off) == QZ_OK);
    /* Within the quantisation: a gradient bound on atan2 with every axis off by half a count,
     * sqrt(2) counts in the y-z plane for roll and sqrt(3) in all for pitch. */
    double f[3];
    board_force(kRoll, kPitch, f);
    QZ_CHECK_NEAR((double)off[0], kRoll, sqrt(2.0) * kHalfCount / hypot(f[1], f[2]));
    QZ_CHECK_NEAR((double)off[1], kPitch, sqrt(3.0) * kHalfCount / G);
    /* And, tighter, the tilt of the counts themselves: only the estimator's float residual. */
    double phi_q, theta_q;
    counts_tilt(&in, &phi_q, &theta_q);
    QZ_CHECK_NEAR((double)off[0], phi_q, 2e-4);
    QZ_CHECK_NEAR((double)off[1], theta_q, 2e-4);

    /* Applied: the vehicle restarts in the new frame and, settled again, reads level. The bound is
     * the first measurement's residual (2e-4 rad) plus the second settle's, of the same size. */
    s.level_rad[0] = off[0];
    s.level_rad[1] = off[1];
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_OK);
    in.time_us = 0u;
    settle(&v, &in, &out);
    QzEuler e = qz_quat_to_euler(out.estimate.q);
    QZ_CHECK_NEAR((double)e.phi, 0.0, 4e-4);
    QZ_CHECK_NEAR((double)e.theta, 0.0, 4e-4);
    /* The rotated specific force points straight up the airframe's z: the composition is exact. */
    QZ_CHECK_NEAR((double)atan2f(out.imu.acc.rate.y, -out.imu.acc.rate.z), 0.0, 1e-5);
    QZ_CHECK_NEAR((double)atan2f(out.imu.acc.rate.x, -out.imu.acc.rate.z), 0.0, 1e-5);
    /* A second calibration of the levelled board finds the same level, not twice it. */
    float again[2];
    QZ_CHECK(qz_vehicle_level_offsets(&v, again) == QZ_OK);
    QZ_CHECK_NEAR((double)again[0], (double)off[0], 4e-4);
    QZ_CHECK_NEAR((double)again[1], (double)off[1], 4e-4);
}

/* The board-to-airframe matrix is Ry(theta) Rx(phi), the elementary rotations written out. */
static void rotation_is_pitch_after_roll(void)
{
    const float lv[2] = {0.3f, -0.2f};
    QzMat3 r;
    QZ_CHECK(qz_vehicle_level_rotation(lv, &r) == QZ_OK);
    double cp = cos(0.3), sp = sin(0.3), ct = cos(-0.2), st = sin(-0.2);
    const double want[3][3] = {{ct, st * sp, st * cp}, {0.0, cp, -sp}, {-st, ct * sp, ct * cp}};
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            QZ_CHECK_NEAR((double)r.m[i][j], want[i][j], 1e-6);
        }
    }
}

static void settings_out_of_range_are_refused(void)
{
    QzVehicleSettings s = paper_rate();
    QzVehicle v;
    s.level_rad[0] = QZ_LEVEL_MAX_RAD;
    s.level_rad[1] = -QZ_LEVEL_MAX_RAD;
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_OK && v.level.on);
    s.level_rad[0] = 0.36f;
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_ERR_ARG);
    s.level_rad[0] = 0.0f;
    s.level_rad[1] = NAN;
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_ERR_ARG);
    s = paper_rate();
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_OK && !v.level.on);
}

static void refused_unless_settled_at_rest_with_the_estimator(void)
{
    QzVehicleSettings s = paper_rate();
    QzVehicle v;
    QzVehicleOutputs out;
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_OK);
    QzVehicleInputs in = tilted();
    float off[2] = {7.0f, 7.0f};
    qz_step(&v, &in, &out);
    QZ_CHECK(qz_vehicle_level_offsets(&v, off) == QZ_ERR_ARG); /* not converged */
    settle(&v, &in, &out);
    for (int k = 0; k < 20; k++) { /* rocked: no longer at rest */
        in.gyro_counts[0] = counts(k % 2 ? 20.0f : -20.0f);
        qz_step(&v, &in, &out);
        in.time_us += 100000u;
    }
    QZ_CHECK(qz_vehicle_level_offsets(&v, off) == QZ_ERR_ARG);
    /* A board tilted past QZ_LEVEL_MAX_RAD is a mounting error, not a level. */
    in = tilted();
    double f[3];
    board_force(25.0 * DEG, 0.0, f);
    for (int i = 0; i < 3; i++) {
        in.acc_counts[i] = acc_counts((float)f[i]);
    }
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_OK);
    settle(&v, &in, &out);
    QZ_CHECK(out.estimate.at_rest && qz_vehicle_level_offsets(&v, off) == QZ_ERR_ARG);
    /* The paper's gyro-only integrator has no vertical to level. */
    s.estimator = QZ_ESTIMATOR_PAPER;
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_OK);
    in = tilted();
    settle(&v, &in, &out);
    QZ_CHECK(qz_vehicle_level_offsets(&v, off) == QZ_ERR_ARG);
    QZ_CHECK(off[0] == 7.0f && off[1] == 7.0f); /* untouched */
}

/* A vehicle slid into place: the rest detector holds again after rest_time_s, but the
 * accelerometer low-pass still carries the slide's linear accelerations (0.65 deg of tilt error
 * right after it, 0.16 deg four seconds later), so the level waits for 3 tau_acc of stillness. */
static void waits_three_time_constants_after_being_moved(void)
{
    QzVehicleSettings s = paper_rate();
    QzVehicle v;
    QzVehicleOutputs out;
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_OK);
    QzVehicleInputs in = tilted();
    settle(&v, &in, &out);
    double phi_q, theta_q;
    counts_tilt(&in, &phi_q, &theta_q);
    QzVehicleInputs slide = in;
    double f[3];
    board_force(kRoll, kPitch, f);
    for (int k = 0; k < 10; k++) { /* 0.75 m forward: 3 m/s^2 for 0.5 s, then braked as hard */
        slide.acc_counts[0] = acc_counts((float)(f[0] + (k < 5 ? 3.0 : -3.0)));
        slide.time_us = in.time_us;
        qz_step(&v, &slide, &out);
        in.time_us += 100000u;
    }
    float off[2];
    double still = 0.0, peak = 0.0;
    bool refused_at_rest = false;
    while (qz_vehicle_level_offsets(&v, off) != QZ_OK && still < 30.0) {
        refused_at_rest |= out.estimate.at_rest;
        qz_step(&v, &in, &out);
        in.time_us += 100000u;
        still += 0.1;
        peak = fmax(peak, fabs((double)qz_quat_to_euler(out.estimate.q).theta - theta_q));
    }
    double err = fabs((double)off[1] - theta_q);
    printf("  level after %.1f s still: %.4f deg off (%.3f deg at worst while waiting)\n", still, err / DEG, peak / DEG);
    QZ_CHECK(refused_at_rest);
    QZ_CHECK(still >= 3.0 * (double)s.ahrs.tau_acc_s && still < 3.0 * (double)s.ahrs.tau_acc_s + 1.0);
    QZ_CHECK(err < 0.03 * DEG && peak > 5.0 * err);
}

int main(void)
{
    QZ_RUN(offsets_are_the_board_tilt_and_leave_the_estimate_level);
    QZ_RUN(rotation_is_pitch_after_roll);
    QZ_RUN(settings_out_of_range_are_refused);
    QZ_RUN(refused_unless_settled_at_rest_with_the_estimator);
    QZ_RUN(waits_three_time_constants_after_being_moved);
    QZ_TEST_EXIT();
}
