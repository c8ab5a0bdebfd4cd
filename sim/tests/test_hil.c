/* The simulator's half of HIL: stepped with the pulses of a firmware run outside it, it must fly
 * exactly the run qs_run flies (same order of sensing, stepping and script), and refuse pulses
 * that are not an ESC's. */
#include <math.h>
#include <string.h>

#include "qz_test.h"
#include "qzsim/qs_hil.h"
#include "qzsim/qs_run.h"
#include "qs_test_scenario.h"

enum { ROWS = 2048 };

static double q_run[ROWS * 4];
static uint16_t gyro_run[ROWS * 3], acc_run[ROWS * 3];
static uint8_t armed_run[ROWS];

static const QsCommand SCRIPT[] = {
    {.t_s = 0.0, .kind = QS_CMD_ARM, .value = {1.0}},
    {.t_s = 0.2, .kind = QS_CMD_THROTTLE, .value = {0.5}},
    {.t_s = 0.6, .kind = QS_CMD_TORQUE, .value = {0.05, -0.02, 0.0}, .duration_s = 0.2},
};

static QsScenario scenario(void)
{
    QsScenario sc = qs_test_gimbal_scenario();
    sc.firmware.supervisor.arm_checks = 0u; /* arm at once: the run is short */
    sc.firmware_rate_hz = 500.0;
    sc.duration_s = 1.5;
    sc.log_rate_hz = 500.0;
    sc.commands = SCRIPT;
    sc.n_commands = sizeof SCRIPT / sizeof SCRIPT[0];
    return sc;
}

/* The board's side, played here by the host build of the same vehicle tick. */
static void same_run_as_qs_run(void)
{
    QsScenario sc = scenario();
    QsLog log;
    memset(&log, 0, sizeof log);
    log.capacity = ROWS;
    log.q = q_run;
    log.gyro_raw = gyro_run;
    log.acc_raw = acc_run;
    log.armed = armed_run;
    char err[160];
    QsScenario run_sc = sc;
    QZ_CHECK(qs_run(&run_sc, &log, err, sizeof err) == 0);
    QZ_CHECK(log.count == 751u);

    static QsHil hil;
    QZ_CHECK(qs_hil_init(&hil, &sc, err, sizeof err) == 0);
    static QzVehicle fw;
    QzVehicleSettings s = sc.firmware;
    s.imu_rate_hz = (float)sc.firmware_rate_hz;
    QZ_CHECK(qz_vehicle_init(&fw, &s) == QZ_OK);
    size_t mismatched = 0, armed_ticks = 0;
    for (size_t k = 0; k < log.count; k++) {
        QZ_CHECK(hil.ticks == k);
        QZ_CHECK(hil.time_us == (uint64_t)k * 2000u);
        mismatched += memcmp(hil.sample.gyro_counts, gyro_run + 3 * k, 3 * sizeof(uint16_t)) != 0;
        mismatched += memcmp(hil.sample.acc_counts, acc_run + 3 * k, 3 * sizeof(uint16_t)) != 0;
        mismatched += memcmp(hil.plant.s.q, q_run + 4 * k, 4 * sizeof(double)) != 0;
        QzVehicleInputs in;
        memset(&in, 0, sizeof in);
        in.time_us = hil.time_us;
        memcpy(in.gyro_counts, hil.sample.gyro_counts, sizeof in.gyro_counts);
        memcpy(in.acc_counts, hil.sample.acc_counts, sizeof in.acc_counts);
        in.arm = true;
        in.throttle = hil.t_s >= 0.2 ? 0.5f : 0.0f;
        in.link_ok = true;
        in.battery_v = (float)hil.plant.s.vbat_v;
        QzVehicleOutputs out;
        qz_step(&fw, &in, &out);
        armed_ticks += out.armed;
        mismatched += (out.armed ? 1u : 0u) != armed_run[k];
        QZ_CHECK(qs_hil_step(&hil, out.esc.pulse_us, err, sizeof err) == 0);
    }
    QZ_CHECK(mismatched == 0u);
    QZ_CHECK(armed_ticks > 700u);
    /* The torque pulse and the thrust did move the stand: the comparison is not of a still plant. */
    QZ_CHECK(fabs(q_run[4 * 750 + 1]) + fabs(q_run[4 * 750 + 2]) > 1e-3);
}

static void refuses_what_is_not_a_pulse(void)
{
    QsScenario sc = scenario();
    static QsHil hil;
    char err[160];
    QZ_CHECK(qs_hil_init(&hil, &sc, err, sizeof err) == 0);
    const float bad[][4] = {{1000.0f, NAN, 1000.0f, 1000.0f},
                            {1000.0f, 1000.0f, -1.0f, 1000.0f},
                            {1000.0f, 1000.0f, 1000.0f, 2e5f}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err[0] = '\0';
        QZ_CHECK(qs_hil_step(&hil, bad[i], err, sizeof err) == -1);
        QZ_CHECK(strstr(err, "not an ESC pulse") != NULL);
        QZ_CHECK(hil.ticks == 0u);
    }
    const float stop[4] = {1000.0f, 1000.0f, 1000.0f, 1000.0f};
    QZ_CHECK(qs_hil_step(&hil, stop, err, sizeof err) == 0 && hil.ticks == 1u);
    QZ_CHECK(qs_hil_init(NULL, &sc, err, sizeof err) == -1);
    sc.firmware_rate_hz = 0.0;
    QZ_CHECK(qs_hil_init(&hil, &sc, err, sizeof err) == -1 && strstr(err, "rate_hz") != NULL);
}

int main(void)
{
    QZ_RUN(same_run_as_qs_run);
    QZ_RUN(refuses_what_is_not_a_pulse);
    QZ_TEST_EXIT();
}
