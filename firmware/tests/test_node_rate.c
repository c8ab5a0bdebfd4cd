/* The node at its default loop rate (1 kHz, issue 7) and at the paper's 10 Hz: which modes fly,
 * telemetry at the same rates in time whatever the tick rate, and spread over the ticks. */
#include "qz_node_test.h"

static Bench b;

static void gcs_set_mode(Bench *bb, float mode)
{
    gcs_command(bb, MAV_CMD_DO_SET_MODE, (float)MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode, 0, 0, 0, 0, 0);
}

/* Linked ticks with MANUAL_CONTROL at throttle z; the ATTITUDE frames seen are counted. */
static int fly_for(Bench *bb, double seconds, int16_t z)
{
    int attitude = 0;
    const int ticks = (int)(seconds * 1e6 / (double)bb->dt_us);
    for (int k = 0; k < ticks; k++) {
        gcs_heartbeat(bb);
        gcs_manual(bb, z);
        bench_tick(bb);
        attitude += bench_count(bb, MAVLINK_MSG_ID_ATTITUDE);
    }
    return attitude;
}

static void the_default_loop_is_1_khz_and_flies_stabilized(void)
{
    bench_init_store(&b, NULL); /* nothing stored: the defaults */
    QZ_CHECK_NEAR(b.node.vehicle.settings.imu_rate_hz, 1000.0, 0.0);
    QZ_CHECK(b.dt_us == 1000u);
    gcs_heartbeat(&b);
    gcs_set_mode(&b, (float)QZ_FLIGHT_STABILIZED);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_DO_SET_MODE) == MAV_RESULT_ACCEPTED);
    bench_arm(&b);
    QZ_CHECK(b.out.vehicle.armed);
    /* Half throttle, level and still: STABILIZED flies (custom_mode 3, as HEARTBEAT reports), the
     * four pulses sit well above the stop pulse, and ATTITUDE comes at its 10 Hz in time. */
    int attitude = fly_for(&b, 1.0, 500);
    QZ_CHECK(b.out.vehicle.armed && b.out.custom_mode == QZ_FLIGHT_STABILIZED);
    QZ_CHECK(attitude >= 9 && attitude <= 11);
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        QZ_CHECK(b.out.vehicle.esc.pulse_us[i] > 1100.0f); /* the stop pulse is 1000 us (5 % at 50 Hz) */
    }
}

static void the_papers_10_hz_loop_flies_open_loop_and_refuses_stabilized(void)
{
    bench_init(&b); /* IMU_RATE 10 */
    QZ_CHECK(b.dt_us == 100000u);
    gcs_heartbeat(&b);
    gcs_set_mode(&b, (float)QZ_FLIGHT_STABILIZED);
    bench_tick(&b);
    bench_arm(&b);
    QZ_CHECK(b.out.vehicle.armed);
    /* The controller's filters need a faster loop: the vehicle flies OPEN_LOOP and says so. */
    int attitude = fly_for(&b, 1.0, 500);
    QZ_CHECK(b.out.vehicle.armed && b.out.custom_mode == QZ_FLIGHT_OPEN_LOOP);
    QZ_CHECK((b.out.vehicle.flags & QZ_VEHICLE_MODE_REFUSED) != 0u);
    QZ_CHECK(attitude >= 9 && attitude <= 11);
}

static void at_1_khz_no_two_telemetry_streams_share_a_tick(void)
{
    /* Streams due together would make one tick carry every message (the worst-case tick cost and
     * a burst on the radio); staggered, each tick sends at most one. */
    bench_init_store(&b, NULL);
    int most = 0, total = 0;
    for (int k = 0; k < 2000; k++) {
        bench_tick(&b);
        int streams = b.n_frames - bench_count(&b, MAVLINK_MSG_ID_STATUSTEXT); /* events are no stream */
        most = streams > most ? streams : most;
        total += streams;
    }
    QZ_CHECK(most == 1);
    QZ_CHECK(total >= 60); /* 2 s of the default rates: ~30 messages a second */
}

int main(void)
{
    QZ_RUN(at_1_khz_no_two_telemetry_streams_share_a_tick);
    QZ_RUN(the_default_loop_is_1_khz_and_flies_stabilized);
    QZ_RUN(the_papers_10_hz_loop_flies_open_loop_and_refuses_stabilized);
    QZ_TEST_EXIT();
}
