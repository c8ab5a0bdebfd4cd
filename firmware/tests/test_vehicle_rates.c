/* The loop rate and its dividers: the estimator on the mean of each window of samples, the
 * controller's torque held between its updates (issue 7: "estimator and controller may run at
 * divided rates"). */
#include "qz_vehicle_test.h"

static QzVehicle vehicle_at(float rate_hz, uint8_t ahrs_divider, uint8_t control_divider)
{
    QzVehicleSettings s = qz_vehicle_default_settings();
    s.imu_rate_hz = rate_hz;
    s.ahrs_divider = ahrs_divider;
    s.control_divider = control_divider;
    QzVehicle v;
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_OK);
    return v;
}

/* Sample k of a wobbling, tilting board: every count moves each millisecond. */
static QzVehicleInputs wobble(int k)
{
    QzVehicleInputs in = at_rest(1000u * (uint64_t)(k + 1));
    float t = 0.001f * (float)k;
    in.gyro_counts[0] = counts(40.0f * sinf(6.0f * t));
    in.gyro_counts[1] = counts(25.0f * cosf(4.0f * t) + (float)(k & 1));
    in.gyro_counts[2] = counts(10.0f * sinf(2.0f * t));
    in.acc_counts[0] = acc_counts(2.0f * sinf(3.0f * t));
    in.acc_counts[1] = acc_counts(1.5f * cosf(5.0f * t));
    in.acc_counts[2] = acc_counts(-9.80665f + 0.5f * sinf(7.0f * t));
    return in;
}

static void an_8_khz_loop_with_the_estimator_at_1_khz_estimates_as_a_1_khz_loop(void)
{
    /* The same 1 kHz samples, each held for 8 ticks of an 8 kHz loop whose estimator runs every 8th
     * tick: its window means are the 1 kHz samples, so it must give the 1 kHz loop's attitude and
     * bias (to float rounding of the 8-sample sums). */
    QzVehicle a = vehicle_at(1000.0f, 1u, 1u), b = vehicle_at(8000.0f, 8u, 1u);
    QzVehicleOutputs oa, ob;
    double worst = 0.0;
    for (int k = 0; k < 3000; k++) {
        QzVehicleInputs in = wobble(k);
        qz_step(&a, &in, &oa);
        for (int j = 0; j < 8; j++) {
            in.time_us = 1000u * (uint64_t)k + 125u * (uint64_t)(j + 1);
            qz_step(&b, &in, &ob);
        }
        QZ_CHECK(!(ob.flags & (QZ_VEHICLE_TIME_REJECTED | QZ_VEHICLE_SAMPLE_REJECTED)));
        const float d[4] = {oa.estimate.q.w - ob.estimate.q.w, oa.estimate.q.x - ob.estimate.q.x, oa.estimate.q.y - ob.estimate.q.y, oa.estimate.q.z - ob.estimate.q.z};
        for (int i = 0; i < 4; i++) {
            worst = fmax(worst, fabs((double)d[i]));
        }
    }
    printf("  worst quaternion difference over 3 s: %.2g\n", worst);
    QZ_CHECK(worst < 2e-5);
    QZ_CHECK_NEAR(oa.estimate.gyro_bias.x, ob.estimate.gyro_bias.x, 1e-6);
    QZ_CHECK(oa.estimate.converged == ob.estimate.converged);
}

static void a_railed_sample_is_left_out_of_its_window(void)
{
    QzVehicle v = vehicle_at(4000.0f, 4u, 1u);
    QzVehicleOutputs out;
    QzVehicleInputs in = at_rest(250u);
    for (int j = 0; j < 4; j++) { /* one window: its second gyro sample railed */
        in.gyro_counts[1] = j == 1 ? 1023u : counts(0.0f);
        qz_step(&v, &in, &out);
        in.time_us += 250u;
    }
    QZ_CHECK(!(out.flags & QZ_VEHICLE_SAMPLE_REJECTED)); /* the other three made the window */
    /* level to the accelerometer's quantisation (0.105 m/s^2 a count: 0.6 deg) */
    QZ_CHECK(isfinite(out.estimate.q.w) && fabsf(qz_quat_to_euler(out.estimate.q).phi) < 0.01f);
    for (int j = 0; j < 4; j++) { /* the next: all railed, so the update is rejected */
        in.gyro_counts[1] = 1023u;
        qz_step(&v, &in, &out);
        in.time_us += 250u;
    }
    QZ_CHECK(out.flags & QZ_VEHICLE_SAMPLE_REJECTED);
    QZ_CHECK(isfinite(out.estimate.q.w) && isfinite(out.estimate.q.x) && isfinite(out.estimate.q.y) && isfinite(out.estimate.q.z));
}

static void the_controller_holds_its_torque_between_updates_and_the_throttle_does_not_wait(void)
{
    QzVehicle v = vehicle_at(1000.0f, 1u, 4u);
    QzVehicleOutputs out;
    QzVehicleInputs in = at_rest(1000u);
    for (int k = 0; k < 7000; k++) { /* 7 s still: converged, bias found at rest */
        in.gyro_counts[0] = (uint16_t)(counts(0.0f) + (k & 1));
        qz_step(&v, &in, &out);
        in.time_us += 1000u;
    }
    in.arm = true;
    in.mode = QZ_FLIGHT_STABILIZED;
    qz_step(&v, &in, &out); /* armed, and the controller's first update */
    QZ_CHECK(out.armed);
    in.throttle = 0.5f;
    QzVec3 last = out.control.torque_nm;
    int changes = 0, changes_off_update = 0;
    for (int k = 0; k < 40; k++) {
        in.time_us += 1000u;
        in.gyro_counts[0] = counts(30.0f * (float)(k % 5)); /* a rolling board: the rate error moves */
        in.throttle = k == 10 ? 0.6f : in.throttle;        /* on a tick between updates */
        qz_step(&v, &in, &out);
        QZ_CHECK(out.control.mode == QZ_FLIGHT_STABILIZED);
        const bool changed = out.control.torque_nm.x != last.x || out.control.torque_nm.y != last.y || out.control.torque_nm.z != last.z;
        changes += changed;
        changes_off_update += changed && (k + 1) % 4 != 0; /* updates: the arming tick, then every 4th */
        last = out.control.torque_nm;
        if (k == 10) {
            QZ_CHECK(out.motors.throttle[0] > 0.55f); /* the new throttle at once */
        }
    }
    QZ_CHECK(changes >= 8 && changes_off_update == 0);
}

static void dividers_outside_1_to_16_are_refused(void)
{
    QzVehicle v = vehicle_at(1000.0f, 1u, 1u);
    QzVehicleSettings s = qz_vehicle_default_settings();
    s.ahrs_divider = 0u;
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_ERR_ARG);
    s.ahrs_divider = 17u;
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_ERR_ARG);
    s = qz_vehicle_default_settings();
    s.control_divider = 0u;
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_ERR_ARG);
    QZ_CHECK(v.settings.control_divider == 1u);
}

int main(void)
{
    QZ_RUN(an_8_khz_loop_with_the_estimator_at_1_khz_estimates_as_a_1_khz_loop);
    QZ_RUN(a_railed_sample_is_left_out_of_its_window);
    QZ_RUN(the_controller_holds_its_torque_between_updates_and_the_throttle_does_not_wait);
    QZ_RUN(dividers_outside_1_to_16_are_refused);
    QZ_TEST_EXIT();
}
