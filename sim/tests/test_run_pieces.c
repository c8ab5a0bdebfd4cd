/* The lockstep runner in pieces (qs_run_start, qs_run_advance): cut anywhere, the same run as one
 * qs_run call, bit for bit. The Python runner relies on it to stop between pieces on a signal. */
#include <string.h>

#include "qz_test.h"
#include "qzsim/qs_run.h"
#include "qs_test_scenario.h"

enum { ROWS = 512 };

/* Every field of the log (static: too big for a QEMU-sized stack). */
typedef struct {
    double t[ROWS], pos[ROWS * 3], vel[ROWS * 3], q[ROWS * 4], omega[ROWS * 3], q_est[ROWS * 4];
    double euler_est[ROWS * 3], motor_w[ROWS * 4], esc_duty[ROWS * 4], vbat[ROWS], ibat[ROWS], soc[ROWS];
    double table_rate[ROWS], table_setpoint[ROWS];
    uint16_t gyro_raw[ROWS * 3], acc_raw[ROWS * 3];
    uint8_t armed[ROWS], flight_mode[ROWS];
    uint32_t fw_flags[ROWS], sup_events[ROWS];
    int8_t failsafe[ROWS], refused_check[ROWS];
} Buffers;

static Buffers whole, cut;

static QsLog log_of(Buffers *b)
{
    memset(b, 0, sizeof *b);
    QsLog log = {ROWS, 0, b->t, b->pos, b->vel, b->q, b->omega, b->q_est, b->euler_est, b->gyro_raw,
                 b->acc_raw, b->motor_w, b->esc_duty, b->vbat, b->ibat, b->soc, b->table_rate,
                 b->table_setpoint, b->armed, b->fw_flags, b->sup_events, b->failsafe, b->refused_check,
                 b->flight_mode};
    return log;
}

/* Armed on the stand with a gust, logged every 10th tick, so that a piece can end between rows
 * with events pending, inside a force and between ESC frames. */
static const QsCommand kCommands[4] = {{0.5, QS_CMD_ARM, 0, {1.0, 0.0, 0.0}, 0.0},
                                       {1.0, QS_CMD_THROTTLE, 0, {0.4, 0.0, 0.0}, 0.0},
                                       {1.5, QS_CMD_TORQUE, 0, {0.0, 0.02, 0.0}, 0.3},
                                       {2.5, QS_CMD_ARM, 0, {0.0, 0.0, 0.0}, 0.0}};

static QsScenario scenario(void)
{
    QsScenario sc = qs_test_gimbal_scenario();
    sc.firmware.supervisor.arm_checks &= ~((1u << QZ_CHECK_GYRO_CALIBRATED) | (1u << QZ_CHECK_ESTIMATOR));
    sc.firmware_rate_hz = 1000.0;
    sc.duration_s = 3.0;
    sc.log_rate_hz = 100.0;
    sc.commands = kCommands;
    sc.n_commands = 4;
    return sc;
}

static void any_cut_gives_the_run_of_one_call(void)
{
    QsScenario a = scenario();
    QsLog la = log_of(&whole);
    char err[160];
    QZ_CHECK(qs_run(&a, &la, err, sizeof err) == 0);
    QZ_CHECK(la.count == 301u);
    QZ_CHECK(whole.armed[100] == 1u);

    const size_t pieces[] = {1u, 7u, 333u, 3001u};
    for (size_t p = 0; p < sizeof pieces / sizeof pieces[0]; p++) {
        QsScenario b = scenario();
        QsLog lb = log_of(&cut);
        QsRun run;
        QZ_CHECK(qs_run_start(&run, &b, &lb, err, sizeof err) == 0);
        QZ_CHECK(run.ticks == 3001u && qs_run_ticks(&b) == 3001u);
        size_t left = run.ticks, calls = 0;
        while (left > 0) {
            size_t before = left;
            left = qs_run_advance(&run, pieces[p]);
            QZ_CHECK(before - left == (pieces[p] < before ? pieces[p] : before));
            calls++;
        }
        QZ_CHECK(calls == (3001u + pieces[p] - 1u) / pieces[p]);
        QZ_CHECK(lb.count == la.count);
        QZ_CHECK(memcmp(&whole, &cut, sizeof whole) == 0);
        QZ_CHECK(memcmp(&a.plant.s, &b.plant.s, sizeof a.plant.s) == 0);
    }
}

static void a_finished_or_empty_piece_changes_nothing(void)
{
    QsScenario sc = scenario();
    QsLog log = log_of(&cut);
    QsRun run;
    char err[160];
    QZ_CHECK(qs_run_start(&run, &sc, &log, err, sizeof err) == 0);
    QZ_CHECK(log.count == 0u);
    QZ_CHECK(qs_run_advance(&run, 0u) == 3001u);
    QZ_CHECK(log.count == 0u && sc.plant.s.time_s == 0.0);
    QZ_CHECK(qs_run_advance(&run, 10u) == 2991u);
    QZ_CHECK(log.count == 1u); /* ticks 0..9: the row of tick 0 */
    QZ_CHECK(qs_run_advance(&run, (size_t)-1) == 0u);
    const double t_end = sc.plant.s.time_s;
    QZ_CHECK(qs_run_advance(&run, 5u) == 0u);
    QZ_CHECK(log.count == 301u && sc.plant.s.time_s == t_end);
}

static void a_bad_scenario_does_not_start(void)
{
    QsScenario sc = scenario();
    sc.log_rate_hz = 2000.0; /* above the firmware rate */
    QsLog log = log_of(&cut);
    QsRun run;
    char err[160] = "";
    QZ_CHECK(qs_run_start(&run, &sc, &log, err, sizeof err) == -1);
    QZ_CHECK(strstr(err, "log_rate_hz") != NULL);
}

int main(void)
{
    QZ_RUN(any_cut_gives_the_run_of_one_call);
    QZ_RUN(a_finished_or_empty_piece_changes_nothing);
    QZ_RUN(a_bad_scenario_does_not_start);
    QZ_TEST_EXIT();
}
