/* One vehicle tick end to end: ADC counts in, attitude and ESC pulses out. */
#include "qz_vehicle_test.h"

#include <string.h>

static QzVehicle make(void)
{
    QzVehicleSettings s = paper_rate();
    QzVehicle v;
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_OK);
    return v;
}

/* Still and level until the estimator has converged (2 tau_acc = 6 s) and found the bias at rest,
 * which the supervisor's arming checks ask for; the gyro's noise is one count on x every other
 * sample, as a live sensor's (a frozen one is a fault). */
static void settle(QzVehicle *v, QzVehicleInputs *in, QzVehicleOutputs *out)
{
    for (int k = 0; k < 70; k++) {
        in->gyro_counts[0] = (uint16_t)(counts(0.0f) + (k & 1));
        qz_step(v, in, out);
        in->time_us += 100000u;
    }
    in->gyro_counts[0] = counts(0.0f);
}

static void disarmed_vehicle_outputs_stop_pulses_whatever_the_throttle(void)
{
    QzVehicle v = make();
    QzVehicleOutputs out;
    QzVehicleInputs in = at_rest(0u);
    in.throttle = 1.0f;
    qz_step(&v, &in, &out);
    QZ_CHECK(!out.armed);
    for (int i = 0; i < 4; i++) {
        QZ_CHECK_NEAR(out.esc.pulse_us[i], 1000.0, 1e-3);
    }
}

static void arming_waits_for_the_estimator(void)
{
    QzVehicle v = make();
    QzVehicleOutputs out;
    QzVehicleInputs in = at_rest(0u);
    in.arm = true;
    qz_step(&v, &in, &out);
    QZ_CHECK(!out.armed && (out.flags & QZ_VEHICLE_ARM_REFUSED));
    QZ_CHECK(out.decision.supervisor.refused_check == QZ_CHECK_GYRO_CALIBRATED ||
             out.decision.supervisor.refused_check == QZ_CHECK_ESTIMATOR);
}

static void arming_needs_low_throttle_and_speed_command_reaches_all_motors(void)
{
    QzVehicle v = make();
    QzVehicleOutputs out;
    QzVehicleInputs in = at_rest(0u);
    settle(&v, &in, &out);
    in.arm = true;
    in.throttle = 0.5f;
    qz_step(&v, &in, &out);
    QZ_CHECK(!out.armed && (out.flags & QZ_VEHICLE_ARM_REFUSED));
    QZ_CHECK(out.decision.supervisor.refused_check == QZ_CHECK_THROTTLE_LOW);
    in.time_us += 100000u;
    in.arm = false; /* a refused request is asked again: off, then on */
    in.throttle = 0.0f;
    qz_step(&v, &in, &out);
    in.time_us += 100000u;
    in.arm = true;
    qz_step(&v, &in, &out);
    QZ_CHECK(out.armed);
    in.time_us += 100000u;
    in.throttle = 0.5f;
    qz_step(&v, &in, &out);
    const float min[4] = {5.4f, 5.4f, 5.5f, 6.0f};
    for (int i = 0; i < 4; i++) {
        /* Open loop: the same throttle to every motor, mapped into its own Table-2 range. */
        QZ_CHECK_NEAR(out.motors.throttle[i], 0.5, 1e-5);
        QZ_CHECK_NEAR(out.esc.duty_pct[i], min[i] + 0.5f * (7.6f - min[i]), 1e-4);
    }
    in.time_us += 100000u;
    in.arm = false; /* "off" from the ground station */
    qz_step(&v, &in, &out);
    QZ_CHECK(!out.armed);
    QZ_CHECK_NEAR(out.esc.duty_pct[3], 5.0, 1e-6);
}

/* The default gyro's reading (deg/s) for a count, by the voltage chain. */
static float reading_dps(uint16_t c) { return ((float)c * 3.3f / 1023.0f - 1.35f) / 0.002f; }

static void default_estimator_finds_the_tilt_from_the_accelerometer_counts(void)
{
    /* Pitched up 20 deg at rest for 30 s: f = g (sin 20, 0, -cos 20). One accelerometer count is
     * 0.105 m/s^2, so the tilt is known to ~0.6 deg. The gyro's zero count reads 0.8 deg/s on
     * every axis (1.35 V falls between counts): the estimator must learn that as bias at rest,
     * or its drift (0.8 deg/s x tau_acc = 2.4 deg) would show. */
    QzVehicle v = make();
    QzVehicleOutputs out;
    QzVehicleInputs in = at_rest(0u);
    float th = 20.0f * 0.0174532925f;
    in.acc_counts[0] = acc_counts(9.80665f * sinf(th));
    in.acc_counts[2] = acc_counts(-9.80665f * cosf(th));
    for (int k = 0; k < 300; k++) {
        in.time_us = 100000u * (uint64_t)k;
        qz_step(&v, &in, &out);
    }
    QZ_CHECK_NEAR(out.estimate.gyro_bias.x * 57.29578f, ((float)counts(0.0f) * 3.3f / 1023.0f - 1.35f) / 0.002f, 0.05);
    QZ_CHECK_NEAR(qz_quat_to_euler(out.estimate.q).theta * 57.29578f, 20.0, 0.6);
    QZ_CHECK_NEAR(qz_quat_to_euler(out.estimate.q).phi * 57.29578f, 0.0, 0.6);
    QZ_CHECK(out.estimate.at_rest);
    QZ_CHECK(!(out.flags & QZ_VEHICLE_SAMPLE_REJECTED));
    /* A railed accelerometer is flagged and left out. */
    in.time_us += 100000u;
    in.acc_counts[1] = 0;
    qz_step(&v, &in, &out);
    QZ_CHECK(out.flags & QZ_VEHICLE_ACC_SATURATED);
    QZ_CHECK(out.flags & QZ_VEHICLE_SAMPLE_REJECTED);
    QZ_CHECK_NEAR(qz_quat_to_euler(out.estimate.q).theta * 57.29578f, 20.0, 0.6);
}

static void a_rolling_table_is_integrated_from_adc_counts(void)
{
    /* 10 Hz samples of a table turning about x at ~20 deg/s. The ADC quantises every axis (the
     * zero-rate count itself reads 0.8 deg/s), so the body turns at the constant measured rate w:
     * the attitude after 5 s must be exp(w * 5 s). */
    QzVehicleSettings s = paper_rate();
    s.estimator = QZ_ESTIMATOR_PAPER; /* the paper's gyro-only integration */
    QzVehicle v;
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_OK);
    QzVehicleOutputs out;
    QzVehicleInputs in = at_rest(0u);
    in.gyro_counts[0] = counts(20.0f);
    for (int k = 0; k <= 50; k++) {
        in.time_us = 100000u * (uint64_t)k;
        qz_step(&v, &in, &out);
    }
    QzVec3 w = qz_vec3_scale(qz_vec3(reading_dps(in.gyro_counts[0]), reading_dps(in.gyro_counts[1]),
                                     reading_dps(in.gyro_counts[2])), 0.0174532925f);
    QzQuat exact = qz_quat_from_rotvec(qz_vec3_scale(w, 5.0f));
    QzQuat e = qz_quat_mul(qz_quat_conj(out.estimate.q), exact);
    float err = 2.0f * atan2f(sqrtf(e.x * e.x + e.y * e.y + e.z * e.z), fabsf(e.w));
    QZ_CHECK(err < 1e-4f);
    QZ_CHECK_NEAR(qz_quat_to_euler(out.estimate.q).phi * 57.29578f, 100.8, 0.5);
    QZ_CHECK(out.flags == 0); /* 5 s of unchanged counts at 10 Hz is not yet a frozen gyro */
}

static void bad_time_and_bad_throttle_are_flagged_and_safe(void)
{
    QzVehicle v = make();
    QzVehicleOutputs out;
    QzVehicleInputs in = at_rest(1000000u);
    qz_step(&v, &in, &out);
    /* did not advance */
    QZ_CHECK(qz_step(&v, &in, &out) == QZ_ERR_TIME);
    QZ_CHECK(out.flags & QZ_VEHICLE_TIME_REJECTED);
    in.time_us = 900000u; /* went back */
    QZ_CHECK(qz_step(&v, &in, &out) == QZ_ERR_TIME);
    in.time_us = 3000000u; /* a 2 s gap: longer than the integrator's max_dt, not integrated */
    QZ_CHECK(qz_step(&v, &in, &out) == QZ_ERR_TIME);
    in.time_us = 3100000u;
    settle(&v, &in, &out);
    in.arm = true;
    in.throttle = NAN;
    qz_step(&v, &in, &out);
    QZ_CHECK(out.flags & QZ_VEHICLE_THROTTLE_INVALID);
    QZ_CHECK(out.armed); /* NaN counts as zero throttle, so arming is allowed ... */
    QZ_CHECK_NEAR(out.esc.duty_pct[0], 5.4, 1e-5); /* ... and the motors idle */
    in.time_us += 100000u;
    in.gyro_counts[1] = 1023;
    qz_step(&v, &in, &out);
    QZ_CHECK(out.flags & QZ_VEHICLE_GYRO_SATURATED);
}

/* Kill and failsafes stop the motors in the tick they act: the stop pulse leaves with that tick's
 * ESC output, so within one ESC period of the event. */
static void kill_and_failsafes_stop_the_motors_in_the_same_tick(void)
{
    for (int cause = 0; cause < 4; cause++) {
        QzVehicle v = make();
        QzVehicleOutputs out;
        QzVehicleInputs in = at_rest(0u);
        settle(&v, &in, &out);
        in.arm = true;
        qz_step(&v, &in, &out);
        in.time_us += 100000u;
        in.throttle = 0.4f;
        qz_step(&v, &in, &out);
        QZ_CHECK(out.armed && out.esc.duty_pct[0] > 6.0f);
        in.time_us += 100000u;
        if (cause == 0) in.kill = true;
        if (cause == 1) in.link_ok = false;
        if (cause == 2) in.battery_v = 9.0f; /* 3 V per cell: below FS_MIN_BAT_V ... */
        if (cause == 3) in.gyro_counts[2] = 0; /* railed: a gyro fault */
        int ticks = 0;
        do { /* ... for FS_BAT_S (2 s); a gyro fault for FS_GYRO_S (0.1 s) */
            in.gyro_counts[0] = (uint16_t)(counts(0.0f) + (ticks & 1)); /* a live gyro's noise */
            qz_step(&v, &in, &out);
            in.time_us += 100000u;
            ticks++;
        } while (out.armed && ticks < 40);
        QZ_CHECK(!out.armed);
        QZ_CHECK(cause == 0 ? (out.decision.supervisor.events & QZ_SUP_EVENT_KILLED) != 0u
                            : (out.decision.supervisor.events & QZ_SUP_EVENT_FAILSAFE) != 0u);
        QZ_CHECK(cause != 2 || (ticks >= 20 && ticks <= 21));
        for (int i = 0; i < 4; i++) {
            QZ_CHECK_NEAR(out.esc.duty_pct[i], 5.0, 1e-6); /* the stop pulse, this tick */
        }
    }
}

static void a_frozen_gyro_is_a_fault(void)
{
    QzVehicle v = make();
    QzVehicleOutputs out;
    QzVehicleInputs in = at_rest(0u);
    for (int k = 0; k < 250; k++) { /* 249 repeats of the first counts, 24.9 s at 10 Hz: quiet, maybe */
        qz_step(&v, &in, &out);
        in.time_us += 100000u;
    }
    QZ_CHECK(!(out.flags & QZ_VEHICLE_GYRO_STUCK));
    qz_step(&v, &in, &out); /* the 250th: frozen */
    in.time_us += 100000u;
    QZ_CHECK(out.flags & QZ_VEHICLE_GYRO_STUCK);
    in.gyro_counts[0]++;
    qz_step(&v, &in, &out);
    QZ_CHECK(!(out.flags & QZ_VEHICLE_GYRO_STUCK));
}

static void motor_test_drives_one_motor_while_disarmed(void)
{
    QzVehicle v = make();
    QzVehicleOutputs out;
    QzVehicleInputs in = at_rest(0u);
    in.motor_test = true;
    in.motor_test_motor = 2;
    in.motor_test_throttle = 0.9f; /* capped at MOT_TEST_MAX_THR, 0.2 */
    in.motor_test_s = 1.0f;
    qz_step(&v, &in, &out);
    QZ_CHECK(!out.armed && out.decision.supervisor.state == QZ_SUP_MOTOR_TEST);
    QZ_CHECK_NEAR(out.esc.duty_pct[2], 5.5 + 0.2 * (7.6 - 5.5), 1e-4); /* motor 3's Table-2 range */
    QZ_CHECK_NEAR(out.esc.duty_pct[0], 5.0, 1e-6);
    in.motor_test = false;
    for (int k = 0; k < 10; k++) { /* 1 s later it has ended by itself */
        in.time_us += 100000u;
        qz_step(&v, &in, &out);
    }
    QZ_CHECK(out.decision.supervisor.state == QZ_SUP_DISARMED);
    QZ_CHECK_NEAR(out.esc.duty_pct[2], 5.0, 1e-6);
}

static void invalid_settings_leave_the_vehicle_untouched(void)
{
    QzVehicle v = make();
    QzVehicleSettings s = qz_vehicle_default_settings();
    s.esc.max_duty_pct[0] = 4.0f;
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_ERR_ARG);
    QZ_CHECK_NEAR(v.settings.esc.max_duty_pct[0], 7.6, 1e-6);
    s = qz_vehicle_default_settings();
    s.attitude.step_s = -1.0f;
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_ERR_ARG);
    s = qz_vehicle_default_settings();
    s.ahrs.tau_acc_s = 0.0f;
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_ERR_ARG);
    s = qz_vehicle_default_settings();
    s.estimator = (QzEstimator)5;
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_ERR_ARG);
    s = qz_vehicle_default_settings();
    s.imu_rate_hz = 0.0f;
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_ERR_ARG);
}

int main(void)
{
    QZ_RUN(disarmed_vehicle_outputs_stop_pulses_whatever_the_throttle);
    QZ_RUN(arming_waits_for_the_estimator);
    QZ_RUN(arming_needs_low_throttle_and_speed_command_reaches_all_motors);
    QZ_RUN(kill_and_failsafes_stop_the_motors_in_the_same_tick);
    QZ_RUN(a_frozen_gyro_is_a_fault);
    QZ_RUN(motor_test_drives_one_motor_while_disarmed);
    QZ_RUN(default_estimator_finds_the_tilt_from_the_accelerometer_counts);
    QZ_RUN(a_rolling_table_is_integrated_from_adc_counts);
    QZ_RUN(bad_time_and_bad_throttle_are_flagged_and_safe);
    QZ_RUN(invalid_settings_leave_the_vehicle_untouched);
    QZ_TEST_EXIT();
}
