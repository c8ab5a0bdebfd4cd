/*
 * The closed loop on the simulated gimbal stand, before the vehicle tick runs it: the plant and
 * the IMU of sim/, and the firmware's pieces at 1 kHz (gyro and accelerometer front end, qz_ahrs,
 * qz_control in STABILIZED, qz_mixer, thrust linearisation, qz_esc). The step metrics are
 * measured on the plant's true attitude, not on the estimate the controller sees.
 */
#include <string.h>

#include "qz_test.h"
#include "quetzal/qz.h"
#include "qzsim/qs_imu.h"
#include "qzsim/qs_plant.h"

static const double kDeg = 3.14159265358979323846 / 180.0;
enum { RATE_HZ = 1000, HOLD_TICKS = 2000, SEEDS = 12, TAIL = 500 }; /* SEEDS: see StepRecord */
#define TIMER_HZ 8000000u /* an 8 MHz timer: 1000 counts across OneShot125's 125 us */

typedef struct {
    QsPlant plant;
    QsImu imu;
    QzGyroSettings gyro, acc;
    QzAhrs ahrs;
    QzControl control;
    QzMixer mixer;
    QzEscSettings esc;
    float collective_n;
    uint8_t saturated;
    int ticks;
} Loop;

/* cal_matrix = (diag(scale) (I + misalignment))^-1 in SI per reading unit, cal_bias = bias:
 * the exact inverse of the sensor model of qs_imu.h at 25 C. */
static void calibrate(QzGyroSettings *g, const QsSensorParams *p)
{
    double a[3][3];
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            a[i][j] = p->scale[i] * p->unit_per_si * (i == j ? 1.0 : p->misalignment[i][j]);
        }
        g->cal_bias[i] = (float)p->bias[i];
    }
    const double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
                       a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                       a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            /* the adjugate: cofactor of a[j][i] */
            const int r0 = (j + 1) % 3, r1 = (j + 2) % 3, c0 = (i + 1) % 3, c1 = (i + 2) % 3;
            g->cal_matrix[i][j] = (float)((a[r0][c0] * a[r1][c1] - a[r0][c1] * a[r1][c0]) / det);
        }
    }
}

static int loop_init(Loop *L, QzEscProtocol protocol, const QzControlSettings *cs, uint64_t seed)
{
    memset(L, 0, sizeof *L);
    L->esc = qz_esc_default_settings();
    L->esc.protocol = protocol;
    QsVehicleParams v;
    qs_vehicle_default_params(&v);
    v.esc_rate_hz = (double)qz_esc_frame_rate_hz(&L->esc, (float)RATE_HZ);
    QsMountParams m;
    qs_mount_default_params(&m, QS_MOUNT_GIMBAL);
    char err[160] = "";
    QsImuParams ip; /* the default noise, sampled at the loop rate */
    qs_imu_default_params(&ip);
    ip.sample_rate_hz = RATE_HZ;
    if (qs_plant_init(&L->plant, &v, &m, 1e-3, err, sizeof err) != 0 ||
        qs_imu_init(&L->imu, &ip, seed, err, sizeof err) != 0) {
        printf("  sim init failed: %s\n", err);
        return -1;
    }
    /* The calibration lab's result: the full 12-parameter model of each sensor (scale,
     * misalignment, bias), so the estimator sees the sensors' remaining noise and drift only. */
    L->gyro = qz_gyro_default_settings();
    L->acc = qz_acc_default_settings();
    calibrate(&L->gyro, &ip.gyro);
    calibrate(&L->acc, &ip.acc);
    QzAhrsSettings as = qz_ahrs_flight_settings(); /* the vehicle's tune, as qz_vehicle uses */
    QzAirframe af = qz_airframe_gaui330x();
    QzMixerSettings ms = qz_airframe_mixer_settings(&af);
    if (qz_ahrs_init(&L->ahrs, &as, 1.0f / RATE_HZ) != QZ_OK ||
        qz_control_init(&L->control, cs, 1.0f / RATE_HZ) != QZ_OK || qz_mixer_init(&L->mixer, &ms) != QZ_OK) {
        printf("  firmware init failed\n");
        return -1;
    }
    /* Hover thrust: on the stand it sets the operating point and the torque authority. */
    L->collective_n = af.mass_kg * qz_gravity();
    return 0;
}

/* One 1 ms tick: sense, estimate, control, mix, send, and the plant's next millisecond. */
static void loop_tick(Loop *L, float roll_stick, float pitch_stick)
{
    double sf[3];
    QsImuSample smp;
    qs_plant_specific_force(&L->plant, L->imu.params.imu_pos_body_m, sf);
    qs_imu_sample(&L->imu, L->plant.s.omega_body_rad_s, sf, L->ticks == 0 ? 0.0 : 1.0 / RATE_HZ, &smp);
    QzGyroSample g = qz_gyro_convert(&L->gyro, smp.gyro_counts);
    QzGyroSample a = qz_gyro_convert(&L->acc, smp.acc_counts);
    qz_ahrs_update(&L->ahrs, g.rate, a.rate);
    QzQuat q = qz_ahrs_quat(&L->ahrs);

    QzVec3 rate_sp = qz_control_stabilized(&L->control, q, roll_stick, pitch_stick, 0.0f);
    QzRateOutput r;
    qz_control_rate(&L->control, rate_sp, L->ahrs.rate, L->saturated, &r);
    QzMixerOutput mix;
    qz_mixer_mix(&L->mixer, L->collective_n, r.torque_nm, &mix);
    L->saturated = qz_control_saturation(mix.flags);
    float throttle[QZ_MOTOR_COUNT];
    qz_control_motor_throttle(&mix, L->control.settings.thrust_model_factor, throttle);
    QzEscOutput esc;
    qz_esc_output_at(&L->esc, true, throttle, (float)RATE_HZ, TIMER_HZ, 0u, &esc);
    /* The plant's ESCs read the widths the timer really sends (whole counts) against their 50 Hz
     * calibration (duty thresholds in % of 20 ms) in any frame; OneShot125's are an eighth. */
    const double us_per_pct = L->esc.protocol == QZ_ESC_ONESHOT125 ? 25.0 : 200.0;
    double duty[QS_MOTORS];
    for (int i = 0; i < QS_MOTORS; i++) duty[i] = (double)esc.compare[i] * (1e6 / TIMER_HZ) / us_per_pct;
    qs_plant_set_duty(&L->plant, duty);
    qs_plant_step(&L->plant, 1.0 / RATE_HZ);
    L->ticks++;
}

/* True 3-2-1 roll or pitch of the plant, rad. */
static double true_angle(const Loop *L, int axis)
{
    const double *q = L->plant.s.q;
    return axis == 0 ? atan2(2.0 * (q[0] * q[1] + q[2] * q[3]), 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]))
                     : asin(fmax(-1.0, fmin(1.0, 2.0 * (q[0] * q[2] - q[3] * q[1]))));
}

/* The sensors' noise makes the attitude wander by 0.1-0.17 deg (1 sigma, below 3 Hz: the gyros'
 * angle random walk through the estimator), up to the 2 % band of a 10 deg step. So the step
 * metrics are those of the mean response over SEEDS seeded runs, as one measures a noisy plant's
 * step response; the runs' spread about that mean is reported beside them. */
typedef struct {
    double sum[HOLD_TICKS], sum_sq[HOLD_TICKS]; /* change from the level before the step, rad */
    double abs_error_sum;                       /* |tail mean - setpoint|, rad, summed */
    bool finite;
} StepRecord;

typedef struct {
    double rise_s, overshoot_pct, settle_s, settle5_s, ss_error_deg, abs_error_deg, spread_deg;
    bool finite;
} StepMetrics;

/* A step of size_deg on one axis from level, held for HOLD_TICKS, added to the record. */
static void record_step(Loop *L, int axis, double size_deg, StepRecord *r)
{
    const float stick = (float)(size_deg * kDeg / (double)L->control.settings.max_tilt_rad);
    double before = 0.0, tail = 0.0;
    for (int k = 0; k < TAIL; k++) {
        loop_tick(L, 0.0f, 0.0f);
        before += true_angle(L, axis) / TAIL;
    }
    for (int k = 0; k < HOLD_TICKS; k++) {
        loop_tick(L, axis == 0 ? stick : 0.0f, axis == 1 ? stick : 0.0f);
        const double d = true_angle(L, axis) - before;
        r->finite = r->finite && isfinite(d);
        r->sum[k] += d;
        r->sum_sq[k] += d * d;
        if (k >= HOLD_TICKS - TAIL) tail += (d + before) / TAIL;
    }
    r->abs_error_sum += fabs(tail - size_deg * kDeg);
}

/* Rise from 10 % to 90 %, overshoot, the last exits from the 2 % and 5 % bands and the error of
 * the last 0.5 s, on the mean response; the spread: the runs' RMS about it over the last 0.5 s. */
static StepMetrics step_metrics(const StepRecord *r, double size_deg)
{
    StepMetrics m = {1e9, 0.0, 0.0, 0.0, 0.0, r->abs_error_sum / SEEDS / kDeg, 0.0, r->finite};
    const double a = size_deg * kDeg;
    double t10 = -1.0, peak = 0.0, tail = 0.0, var = 0.0;
    for (int k = 0; k < HOLD_TICKS; k++) {
        const double d = r->sum[k] / SEEDS, t = (double)(k + 1) / RATE_HZ;
        if (t10 < 0.0 && d >= 0.1 * a) t10 = t;
        if (t10 >= 0.0 && m.rise_s > 1e8 && d >= 0.9 * a) m.rise_s = t - t10;
        peak = fmax(peak, d);
        if (fabs(d - a) > 0.02 * a) m.settle_s = t;
        if (fabs(d - a) > 0.05 * a) m.settle5_s = t;
        if (k >= HOLD_TICKS - TAIL) {
            tail += d / TAIL;
            var += (r->sum_sq[k] / SEEDS - d * d) / TAIL;
        }
    }
    m.overshoot_pct = 100.0 * (peak - a) / a;
    m.ss_error_deg = fabs(tail - a) / kDeg;
    m.spread_deg = sqrt(fmax(var, 0.0)) / kDeg;
    return m;
}

/* 0.05 N*m of roll for 0.1 s while holding level: the largest excursion, and how long from the
 * start of the push until the roll is back (for good) within 2 degrees. */
static void torque_impulse(Loop *L, double *peak_deg, double *recover_s)
{
    *peak_deg = *recover_s = 0.0;
    for (int k = 1; k <= HOLD_TICKS; k++) {
        L->plant.torque_ext_body_nm[0] = k <= 100 ? 0.05 : 0.0;
        loop_tick(L, 0.0f, 0.0f);
        const double d = fabs(true_angle(L, 0)) / kDeg;
        *peak_deg = fmax(*peak_deg, d);
        if (!(d <= 2.0)) *recover_s = (double)k / RATE_HZ;
    }
}

typedef struct {
    StepMetrics roll, pitch;
    double impulse_peak_deg, impulse_recover_s; /* the worst run's */
} RunMetrics;

static StepRecord records[2]; /* roll, pitch; big for a stack */

/* Per seed: level for 8 s (the estimator converges, the gyro bias settles), then the roll step,
 * back to level, the pitch step, back to level, and the torque impulse. */
static int run(QzEscProtocol protocol, const QzControlSettings *cs, RunMetrics *out)
{
    static Loop loop;
    memset(records, 0, sizeof records);
    records[0].finite = records[1].finite = true;
    out->impulse_peak_deg = out->impulse_recover_s = 0.0;
    for (uint64_t seed = 1; seed <= SEEDS; seed++) {
        if (loop_init(&loop, protocol, cs, seed) != 0) return -1;
        for (int k = 0; k < 8 * RATE_HZ; k++) loop_tick(&loop, 0.0f, 0.0f);
        record_step(&loop, 0, 10.0, &records[0]);
        for (int k = 0; k < HOLD_TICKS; k++) loop_tick(&loop, 0.0f, 0.0f);
        record_step(&loop, 1, 10.0, &records[1]);
        for (int k = 0; k < HOLD_TICKS; k++) loop_tick(&loop, 0.0f, 0.0f);
        double peak, recover;
        torque_impulse(&loop, &peak, &recover);
        out->impulse_peak_deg = fmax(out->impulse_peak_deg, peak);
        out->impulse_recover_s = fmax(out->impulse_recover_s, recover);
    }
    out->roll = step_metrics(&records[0], 10.0);
    out->pitch = step_metrics(&records[1], 10.0);
    return 0;
}

static void report(const char *name, const RunMetrics *r)
{
    printf("  %s, mean of %d runs:\n", name, SEEDS);
    for (int i = 0; i < 2; i++) {
        const StepMetrics *m = i == 0 ? &r->roll : &r->pitch;
        printf("    %-5s rise %.3f s, overshoot %.1f %%, settling 2 %% %.3f s / 5 %% %.3f s, steady error "
               "%.3f deg (absolute %.3f deg), runs' spread %.3f deg\n", i == 0 ? "roll" : "pitch", m->rise_s,
               m->overshoot_pct, m->settle_s, m->settle5_s, m->ss_error_deg, m->abs_error_deg, m->spread_deg);
    }
    printf("    0.05 N*m for 0.1 s: peak %.2f deg, back within 2 deg after %.3f s (worst run)\n",
           r->impulse_peak_deg, r->impulse_recover_s);
}

/* The targets with margin: rise 0.15 s, overshoot 10 %, settling 0.4 s, error 0.3 deg.
 * The absolute error (attitude against the truth, after the sensor calibration) is mostly the
 * estimator's, ~0.2 deg with this noise since it finds the gyro bias at rest on the stand: held to
 * the target itself, the control error (step size reached) to the margin. */
static void check_targets(const StepMetrics *m)
{
    QZ_CHECK(m->finite);
    QZ_CHECK(m->rise_s <= 0.12 && m->overshoot_pct <= 8.0);
    QZ_CHECK(m->settle_s <= 0.32);
    QZ_CHECK(m->ss_error_deg <= 0.2 && m->abs_error_deg <= 0.3);
}

static void steps_meet_the_targets_with_fast_escs(void)
{
    QzControlSettings cs = qz_control_default_settings();
    const QzEscProtocol fast[2] = {QZ_ESC_PWM400, QZ_ESC_ONESHOT125};
    const char *names[2] = {"PWM 400 Hz", "OneShot125 at 1 kHz"};
    for (int p = 0; p < 2; p++) {
        RunMetrics r;
        QZ_CHECK(run(fast[p], &cs, &r) == 0);
        report(names[p], &r);
        check_targets(&r.roll);
        check_targets(&r.pitch);
        QZ_CHECK(r.impulse_peak_deg <= 2.5);
        QZ_CHECK(r.impulse_recover_s <= 0.4);
    }
}

/* The paper's 50 Hz ESCs: up to 20 ms before a command is seen, and each held for 20 ms. Stable,
 * no overshoot to speak of, but the held commands leave about 0.3 deg of jitter (1-10 Hz), more
 * than the 2 % band: settling is judged on the 5 % band (docs/control.md). */
static void paper_50_hz_pwm_is_stable(void)
{
    QzControlSettings cs = qz_control_default_settings();
    RunMetrics r;
    QZ_CHECK(run(QZ_ESC_PWM, &cs, &r) == 0);
    report("PWM 50 Hz (the paper's)", &r);
    const StepMetrics *axes[2] = {&r.roll, &r.pitch};
    for (int i = 0; i < 2; i++) {
        QZ_CHECK(axes[i]->finite && axes[i]->rise_s <= 0.15 && axes[i]->overshoot_pct <= 10.0);
        QZ_CHECK(axes[i]->settle5_s <= 0.4 && axes[i]->ss_error_deg <= 0.3 && axes[i]->spread_deg <= 0.5);
    }
    QZ_CHECK(r.impulse_peak_deg <= 3.0);
    QZ_CHECK(r.impulse_recover_s <= 0.5);
}

int main(void)
{
    QZ_RUN(steps_meet_the_targets_with_fast_escs);
    QZ_RUN(paper_50_hz_pwm_is_stable);
    QZ_TEST_EXIT();
}
