/* The supervisor's transitions and refusals, one rule at a time, against issue 7's list. */
#include "qz_test.h"
#include "quetzal/qz_supervisor.h"

#include <math.h>

static QzSupervisorFacts healthy(void)
{
    QzSupervisorFacts f = {0};
    f.dt_s = 0.001f;
    f.link_ok = true;
    f.throttle = 0.0f;
    f.gyro_calibrated = true;
    f.gyro_fault = false;
    f.estimator_converged = true;
    f.estimate_finite = true;
    f.cos_tilt = cosf(0.02f);
    f.battery_v = 12.0f;
    return f;
}

static QzSupervisor fresh(void)
{
    QzSupervisor sup;
    QzSupervisorSettings s = qz_supervisor_default_settings();
    QZ_CHECK(qz_supervisor_init(&sup, &s) == QZ_OK);
    return sup;
}

static QzSupervisorOutputs step(QzSupervisor *sup, QzSupervisorFacts f, QzSupervisorRequests r)
{
    QzSupervisorOutputs out;
    qz_supervisor_step(sup, &f, &r, &out);
    return out;
}

static const QzSupervisorRequests NONE = {0};
static const QzSupervisorRequests ARM = {.arm = true};

static void healthy_vehicle_arms_and_disarms(void)
{
    QzSupervisor sup = fresh();
    QzSupervisorOutputs o = step(&sup, healthy(), ARM);
    QZ_CHECK(o.state == QZ_SUP_ARMED && (o.events & QZ_SUP_EVENT_ARMED) && o.refused_check == -1);
    QzSupervisorRequests off = {.disarm = true};
    o = step(&sup, healthy(), off);
    QZ_CHECK(o.state == QZ_SUP_DISARMED && (o.events & QZ_SUP_EVENT_DISARMED));
}

/* Each check, broken alone, refuses the arm and is the one named. */
static void each_arm_check_refuses_by_name(void)
{
    for (int check = 0; check < QZ_CHECK_COUNT; check++) {
        QzSupervisor sup = fresh();
        QzSupervisorFacts f = healthy();
        if (check == QZ_CHECK_NOT_MOTOR_TEST) {
            QzSupervisorRequests t = {.motor_test = true, .motor_test_motor = 0, .motor_test_throttle = 0.1f,
                                      .motor_test_s = 1.0f};
            QZ_CHECK(step(&sup, f, t).state == QZ_SUP_MOTOR_TEST);
        }
        if (check == QZ_CHECK_LINK) f.link_ok = false;
        if (check == QZ_CHECK_THROTTLE_LOW) f.throttle = 0.3f;
        if (check == QZ_CHECK_GYRO_CALIBRATED) f.gyro_calibrated = false;
        if (check == QZ_CHECK_GYRO_HEALTHY) f.gyro_fault = true;
        if (check == QZ_CHECK_ESTIMATOR) f.estimator_converged = false;
        if (check == QZ_CHECK_TILT) f.cos_tilt = cosf(0.6f); /* 34 deg > 20 */
        if (check == QZ_CHECK_BATTERY) f.battery_v = 10.0f;
        QzSupervisorOutputs o = step(&sup, f, ARM);
        QZ_CHECK(o.state != QZ_SUP_ARMED);
        QZ_CHECK(o.events & QZ_SUP_EVENT_ARM_REFUSED);
        QZ_CHECK(o.refused_check == check);
        QZ_CHECK(qz_arm_check_name(check)[0] != '\0');
    }
}

static void a_disabled_check_is_skipped_and_nan_throttle_refuses(void)
{
    QzSupervisor sup;
    QzSupervisorSettings s = qz_supervisor_default_settings();
    s.arm_checks &= ~(1u << QZ_CHECK_GYRO_CALIBRATED);
    QZ_CHECK(qz_supervisor_init(&sup, &s) == QZ_OK);
    QzSupervisorFacts f = healthy();
    f.gyro_calibrated = false;
    QZ_CHECK(step(&sup, f, ARM).state == QZ_SUP_ARMED);

    QzSupervisor other = fresh();
    f = healthy();
    f.throttle = NAN;
    QZ_CHECK(step(&other, f, ARM).refused_check == QZ_CHECK_THROTTLE_LOW);
    f = healthy();
    f.battery_v = NAN; /* unknown voltage: the battery check cannot refuse */
    QZ_CHECK(step(&other, f, ARM).state == QZ_SUP_ARMED);
}

static void kill_stops_from_every_state(void)
{
    QzSupervisorRequests kill = {.kill = true};
    QzSupervisor sup = fresh();
    step(&sup, healthy(), ARM);
    QzSupervisorOutputs o = step(&sup, healthy(), kill);
    QZ_CHECK(o.state == QZ_SUP_DISARMED && (o.events & QZ_SUP_EVENT_KILLED));

    QzSupervisorRequests t = {.motor_test = true, .motor_test_motor = 2, .motor_test_throttle = 0.1f,
                              .motor_test_s = 3.0f};
    step(&sup, healthy(), t);
    o = step(&sup, healthy(), kill);
    QZ_CHECK(o.state == QZ_SUP_DISARMED && o.motor_test_motor == -1);

    QzSupervisorRequests kill_and_arm = {.kill = true, .arm = true}; /* kill wins */
    QZ_CHECK(step(&sup, healthy(), kill_and_arm).state == QZ_SUP_DISARMED);
}

/* Each failsafe fires once per episode while armed, disarms by default, and names itself. */
static void each_failsafe_disarms_and_is_named(void)
{
    for (int fs = 0; fs < QZ_FS_COUNT; fs++) {
        QzSupervisor sup = fresh();
        QZ_CHECK(step(&sup, healthy(), ARM).state == QZ_SUP_ARMED);
        QzSupervisorFacts f = healthy();
        if (fs == QZ_FS_LINK) f.link_ok = false;
        if (fs == QZ_FS_GYRO) f.gyro_fault = true;
        if (fs == QZ_FS_ESTIMATOR) f.estimate_finite = false;
        if (fs == QZ_FS_TILT) f.cos_tilt = cosf(1.2f); /* 69 deg > 60 */
        if (fs == QZ_FS_BATTERY) f.battery_v = 9.0f;
        if (fs == QZ_FS_COMMAND) f.command_lost = true;
        /* persistence: 0.1 s for the gyro, 2 s for the battery, immediate for the rest */
        float hold_s = fs == QZ_FS_GYRO ? 0.1f : fs == QZ_FS_BATTERY ? 2.0f : 0.0f;
        int ticks_before = (int)(hold_s / f.dt_s) - 2;
        for (int k = 0; k < ticks_before; k++) {
            QZ_CHECK(step(&sup, f, NONE).state == QZ_SUP_ARMED);
        }
        QzSupervisorOutputs o = {.failsafe = -1};
        for (int k = 0; k < 5 && o.failsafe < 0; k++) {
            o = step(&sup, f, NONE);
        }
        QZ_CHECK(o.failsafe == fs);
        QZ_CHECK(o.state == QZ_SUP_DISARMED && (o.events & QZ_SUP_EVENT_FAILSAFE));
        QZ_CHECK(qz_failsafe_name(fs)[0] != '\0');
    }
}

static void a_brief_battery_sag_is_not_a_failsafe(void)
{
    QzSupervisor sup = fresh();
    step(&sup, healthy(), ARM);
    QzSupervisorFacts f = healthy();
    for (int cycle = 0; cycle < 10; cycle++) {
        f.battery_v = 9.0f; /* 1 s under load, then recovers: sag, not an empty pack */
        for (int k = 0; k < 1000; k++) QZ_CHECK(step(&sup, f, NONE).state == QZ_SUP_ARMED);
        f.battery_v = 11.0f;
        QZ_CHECK(step(&sup, f, NONE).state == QZ_SUP_ARMED);
    }
}

static void hold_action_reports_without_disarming(void)
{
    QzSupervisor sup;
    QzSupervisorSettings s = qz_supervisor_default_settings();
    s.action[QZ_FS_LINK] = QZ_SUP_ACTION_HOLD;
    QZ_CHECK(qz_supervisor_init(&sup, &s) == QZ_OK);
    step(&sup, healthy(), ARM);
    QzSupervisorFacts f = healthy();
    f.link_ok = false;
    QzSupervisorOutputs o = step(&sup, f, NONE);
    QZ_CHECK(o.failsafe == QZ_FS_LINK && o.state == QZ_SUP_ARMED);
    o = step(&sup, f, NONE); /* once per episode */
    QZ_CHECK(o.failsafe == -1 && o.state == QZ_SUP_ARMED);
}

static void motor_test_is_disarmed_only_capped_and_timed(void)
{
    QzSupervisor sup = fresh();
    QzSupervisorRequests t = {.motor_test = true, .motor_test_motor = 1, .motor_test_throttle = 0.9f,
                              .motor_test_s = 100.0f};
    QzSupervisorOutputs o = step(&sup, healthy(), t);
    QZ_CHECK(o.state == QZ_SUP_MOTOR_TEST && o.motor_test_motor == 1);
    QZ_CHECK_NEAR(o.motor_test_throttle, 0.2, 1e-6); /* capped at the default 20 % */
    int ticks = 1;
    while (o.state == QZ_SUP_MOTOR_TEST && ticks < 10000) {
        o = step(&sup, healthy(), NONE);
        ticks++;
    }
    QZ_CHECK(o.events & QZ_SUP_EVENT_MOTOR_TEST_ENDED);
    QZ_CHECK(ticks == 5001); /* capped at the default 5 s: 5000 ticks of 1 ms on, then the one it ends */

    QZ_CHECK(step(&sup, healthy(), t).state == QZ_SUP_MOTOR_TEST);
    QzSupervisorRequests stop = {.motor_test = true, .motor_test_motor = 1, .motor_test_throttle = 0.0f,
                                 .motor_test_s = 1.0f};
    o = step(&sup, healthy(), stop);
    QZ_CHECK(o.state == QZ_SUP_DISARMED && (o.events & QZ_SUP_EVENT_MOTOR_TEST_ENDED));

    step(&sup, healthy(), ARM);
    o = step(&sup, healthy(), t);
    QZ_CHECK(o.state == QZ_SUP_ARMED && (o.events & QZ_SUP_EVENT_MOTOR_TEST_REFUSED));
    QzSupervisor d = fresh();
    QzSupervisorRequests bad = {.motor_test = true, .motor_test_motor = 4, .motor_test_throttle = 0.1f,
                                .motor_test_s = 1.0f};
    QZ_CHECK(step(&d, healthy(), bad).events & QZ_SUP_EVENT_MOTOR_TEST_REFUSED);
}

static void bad_settings_are_refused(void)
{
    QzSupervisor sup;
    QzSupervisorSettings s = qz_supervisor_default_settings();
    s.fs_max_tilt_rad = NAN;
    QZ_CHECK(qz_supervisor_init(&sup, &s) == QZ_ERR_ARG);
    s = qz_supervisor_default_settings();
    s.action[QZ_FS_TILT] = 7;
    QZ_CHECK(qz_supervisor_init(&sup, &s) == QZ_ERR_ARG);
    s = qz_supervisor_default_settings();
    s.arm_checks = 1u << QZ_CHECK_COUNT;
    QZ_CHECK(qz_supervisor_init(&sup, &s) == QZ_ERR_ARG);
    QZ_CHECK(qz_arm_check_name(-1)[0] == '\0' && qz_failsafe_name(QZ_FS_COUNT)[0] == '\0');
}

int main(void)
{
    QZ_RUN(healthy_vehicle_arms_and_disarms);
    QZ_RUN(each_arm_check_refuses_by_name);
    QZ_RUN(a_disabled_check_is_skipped_and_nan_throttle_refuses);
    QZ_RUN(kill_stops_from_every_state);
    QZ_RUN(each_failsafe_disarms_and_is_named);
    QZ_RUN(a_brief_battery_sag_is_not_a_failsafe);
    QZ_RUN(hold_action_reports_without_disarming);
    QZ_RUN(motor_test_is_disarmed_only_capped_and_timed);
    QZ_RUN(bad_settings_are_refused);
    QZ_TEST_EXIT();
}
