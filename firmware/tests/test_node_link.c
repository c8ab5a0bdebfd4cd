/* The link layer through the node: framing, garbage, the tx budget, MAVLink 2 signing. */
#include "qz_node_test.h"

static Bench b;

static const uint8_t kKey[32] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16,
                                 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32};
static const uint64_t kNow10us = 30000000000ull; /* ~9.5 years after 2015: any fixed "now" */

static QzLinkStats stats(void)
{
    QzLinkStats s;
    QZ_CHECK(qz_node_link_stats(&b.node, &s) == QZ_OK);
    return s;
}

static void garbage_is_counted_and_never_arms_or_moves_a_motor(void)
{
    bench_init(&b);
    unsigned seed = 12345u;
    for (int k = 0; k < 20; k++) {
        uint8_t junk[400];
        for (size_t i = 0; i < sizeof junk; i++) {
            junk[i] = (uint8_t)qz_test_uniform(&seed, 0.0f, 256.0f);
            if (i % 37 == 0) {
                junk[i] = MAVLINK_STX; /* start bytes, so the parser keeps trying */
            }
        }
        bench_bytes(&b, junk, sizeof junk);
        bench_tick(&b);
        QZ_CHECK(!b.out.vehicle.armed && b.status == QZ_OK);
        for (int i = 0; i < 4; i++) {
            QZ_CHECK_NEAR(b.out.vehicle.esc.pulse_us[i], 1000.0, 1e-3);
        }
    }
    QzLinkStats s = stats();
    QZ_CHECK(s.rx_bytes == 20u * 400u && s.rx_crc_errors > 0u);
    /* After the garbage a real frame still gets through (the parser resynchronises). */
    uint8_t pad[300] = {0};
    bench_bytes(&b, pad, sizeof pad); /* lets a half-read bogus frame run out */
    gcs_command(&b, MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_NAV_TAKEOFF) == MAV_RESULT_UNSUPPORTED);
}

static void a_frame_split_across_ticks_is_parsed_once_whole(void)
{
    bench_init(&b);
    gcs_command(&b, MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0);
    uint8_t frame[MAX_RX];
    size_t n = b.rx_len;
    memcpy(frame, b.rx, n);
    b.rx_len = 0;
    bench_bytes(&b, frame, 7);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_NAV_TAKEOFF) == -1);
    bench_bytes(&b, frame + 7, n - 7);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_NAV_TAKEOFF) == MAV_RESULT_UNSUPPORTED);
    QZ_CHECK(stats().rx_messages == 1u);
}

static void replies_come_before_telemetry_and_none_is_lost_to_a_small_budget(void)
{
    bench_init(&b);
    b.tx_capacity = QZ_NODE_TX_MIN_CAPACITY;
    for (int i = 0; i < 30; i++) {
        gcs_command(&b, MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, (float)i);
    }
    int acks = 0;
    for (int k = 0; k < 10; k++) {
        bench_tick(&b);
        acks += bench_count(&b, MAVLINK_MSG_ID_COMMAND_ACK);
        if (k == 0) {
            /* The first tick: the heartbeat, then ACKs until the room ends; no stream but HEARTBEAT. */
            QZ_CHECK(b.frames[0].msgid == MAVLINK_MSG_ID_HEARTBEAT);
            QZ_CHECK(bench_count(&b, MAVLINK_MSG_ID_ATTITUDE) == 0 && acks >= 10);
        }
    }
    QZ_CHECK(acks == 30 && stats().tx_replies_dropped == 0u);
}

static void bad_arguments_stop_the_motors_and_send_nothing(void)
{
    bench_init(&b);
    bench_arm(&b);
    QZ_CHECK(b.out.vehicle.armed);
    QzNodeInputs in;
    memset(&in, 0, sizeof in);
    in.time_us = b.t_us;
    uint8_t small[16];
    in.tx = small;
    in.tx_capacity = sizeof small;
    QzNodeOutputs out;
    QZ_CHECK(qz_node_step(&b.node, &in, &out) == QZ_ERR_ARG);
    QZ_CHECK(!out.vehicle.armed && out.tx_len == 0u && !b.node.vehicle.armed);
    QZ_CHECK_NEAR(out.vehicle.esc.pulse_us[0], 1000.0, 1e-3);
    QZ_CHECK(qz_node_step(NULL, &in, &out) == QZ_ERR_ARG);
    QZ_CHECK(qz_node_step(&b.node, NULL, &out) == QZ_ERR_ARG);
    QZ_CHECK(qz_node_init(&b.node, NULL, 0) == QZ_ERR_ARG); /* system 0 is broadcast */
}

/* Whether every frame the node sent in the last tick is signed with kKey (checked on the
 * ground's own signing state and stream table). */
static bool all_signed(mavlink_signing_t *ground, mavlink_signing_streams_t *streams)
{
    for (int k = 0; k < b.n_frames; k++) {
        if (!(b.frames[k].incompat_flags & MAVLINK_IFLAG_SIGNED) ||
            !mavlink_signature_check(ground, streams, &b.frames[k])) {
            return false;
        }
    }
    return b.n_frames > 0;
}

static void signing_rejects_unsigned_and_replayed_commands(void)
{
    bench_init(&b);
    qz_node_set_signing_key(&b.node, kKey, kNow10us);
    mavlink_signing_t ground = {0};
    mavlink_signing_streams_t streams = {0};
    memcpy(ground.secret_key, kKey, 32);
    ground.timestamp = kNow10us;

    /* Unsigned: the heartbeat does not make a link, the arm is refused and counted. */
    bench_arm(&b);
    QZ_CHECK(!b.out.vehicle.armed && !b.out.link_ok);
    QZ_CHECK(bench_ack(&b, MAV_CMD_COMPONENT_ARM_DISARM) == MAV_RESULT_DENIED);
    QZ_CHECK(bench_said(&b, "Rejected unsigned"));
    QZ_CHECK(stats().rx_rejected_unsigned == 2u); /* MANUAL_CONTROL and the command */
    QZ_CHECK(all_signed(&ground, &streams));       /* what the node sends is signed too */

    /* Read-only requests are still answered unsigned. */
    mavlink_message_t m;
    mavlink_msg_mission_request_list_pack_status(GCS_SYSID, GCS_COMPID, &b.gcs_tx, &m, NODE_SYSID, 1, 0);
    bench_send(&b, &m);
    bench_tick(&b);
    QZ_CHECK(bench_count(&b, MAVLINK_MSG_ID_MISSION_COUNT) == 1);

    /* Signed with the key: accepted. */
    bench_gcs_key(&b, kKey, kNow10us + 100u);
    bench_settle(&b);
    gcs_heartbeat(&b);
    gcs_manual(&b, 0);
    gcs_command(&b, MAV_CMD_COMPONENT_ARM_DISARM, 1, 0, 0, 0, 0, 0, 0);
    uint8_t replay[MAX_RX];
    size_t n = b.rx_len;
    memcpy(replay, b.rx, n);
    bench_tick(&b);
    QZ_CHECK(b.out.vehicle.armed && b.out.link_ok);
    QZ_CHECK(bench_ack(&b, MAV_CMD_COMPONENT_ARM_DISARM) == MAV_RESULT_ACCEPTED);

    /* The same signed frames again (a replay): dropped and counted, state untouched. */
    gcs_heartbeat(&b);
    gcs_command(&b, MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 0, 0, 0, 0, 0); /* a real disarm, after... */
    uint8_t fresh[MAX_RX];
    size_t nf = b.rx_len;
    memcpy(fresh, b.rx, nf);
    b.rx_len = 0;
    bench_bytes(&b, replay, n); /* ...the replayed arm frames first */
    bench_tick(&b);
    QZ_CHECK(stats().rx_replayed == 3u && b.out.vehicle.armed);
    bench_bytes(&b, fresh, nf);
    bench_tick(&b);
    QZ_CHECK(!b.out.vehicle.armed);

    /* Signed with another key: a bad signature, dropped and counted. */
    uint8_t other[32];
    memcpy(other, kKey, 32);
    other[0] ^= 0xFFu;
    bench_gcs_key(&b, other, kNow10us + 1000000u);
    bench_arm(&b);
    QZ_CHECK(stats().rx_bad_signature == 3u && !b.out.vehicle.armed);
    QZ_CHECK(bench_ack(&b, MAV_CMD_COMPONENT_ARM_DISARM) == -1);
}

/* The signature is compared in constant time (qz_link_rx.c), so each of its six bytes must count:
 * the last as much as the first, where an early-exit compare would have looked first. */
static void a_signature_wrong_in_any_of_its_bytes_is_refused(void)
{
    bench_init(&b);
    qz_node_set_signing_key(&b.node, kKey, kNow10us);
    bench_gcs_key(&b, kKey, kNow10us + 100u);
    bench_settle(&b);
    for (int k = 0; k < 6; k++) {
        gcs_heartbeat(&b);
        gcs_manual(&b, 0);
        gcs_command(&b, MAV_CMD_COMPONENT_ARM_DISARM, 1, 0, 0, 0, 0, 0, 0);
        b.rx[b.rx_len - 1u - (size_t)k] ^= 0x01u; /* the frame ends with its 6 signature bytes */
        bench_tick(&b);
        QZ_CHECK(!b.out.vehicle.armed);
        QZ_CHECK(stats().rx_bad_signature == (uint32_t)k + 1u);
    }
    gcs_heartbeat(&b);
    gcs_manual(&b, 0);
    gcs_command(&b, MAV_CMD_COMPONENT_ARM_DISARM, 1, 0, 0, 0, 0, 0, 0);
    bench_tick(&b);
    QZ_CHECK(b.out.vehicle.armed && stats().rx_bad_signature == 6u);
}

static void unsigned_heartbeats_cannot_hold_off_the_failsafe(void)
{
    bench_init(&b);
    qz_node_set_signing_key(&b.node, kKey, kNow10us);
    bench_gcs_key(&b, kKey, kNow10us);
    bench_arm(&b);
    QZ_CHECK(b.out.vehicle.armed);
    bench_gcs_key(&b, NULL, 0u);
    int ticks = 0;
    while (b.out.vehicle.armed && ticks < 20) {
        gcs_heartbeat(&b);
        bench_tick(&b);
        ticks++;
    }
    QZ_CHECK(ticks == 6 && b.out.failsafe); /* 0.6 s: the first tick past FS_LINK_TIMEOUT */
}

/* The attack: with signing on, each unsigned PARAM_SET for an unknown name was answered with a
 * STATUSTEXT quoting it, unlimited, and during such a flood the ground never heard "Failsafe: no
 * ground link". Answers are now rate-limited and the vehicle's own texts go first. */
static void a_flood_of_unknown_parameter_sets_cannot_hide_the_failsafe(void)
{
    bench_init(&b);
    qz_node_set_signing_key(&b.node, kKey, kNow10us);
    bench_gcs_key(&b, kKey, kNow10us + 100u);
    bench_arm(&b);
    QZ_CHECK(b.out.vehicle.armed);
    bench_gcs_key(&b, NULL, 0u); /* the signed ground goes quiet; an unsigned sender floods */
    int answers = 0, failsafe_said = 0, ticks = 30;  /* 3 s at 10 Hz */
    for (int k = 0; k < ticks; k++) {
        for (int j = 0; j < 60; j++) {
            gcs_param_set(&b, "NO_SUCH_PARAM_X", (float)j);
        }
        bench_tick(&b);
        answers += bench_count_said(&b, "no parameter");
        failsafe_said += bench_count_said(&b, "Failsafe");
    }
    QZ_CHECK(!b.out.vehicle.armed);
    QZ_CHECK(failsafe_said == 1);
    /* At most the burst, then one per 200 ms: 5 + 3 s / 0.2 s. */
    QZ_CHECK(answers >= 10 && answers <= 5 + 15 + 1);
    QZ_CHECK(stats().tx_notices_limited > 1000u);
}

int main(void)
{
    QZ_RUN(garbage_is_counted_and_never_arms_or_moves_a_motor);
    QZ_RUN(a_frame_split_across_ticks_is_parsed_once_whole);
    QZ_RUN(replies_come_before_telemetry_and_none_is_lost_to_a_small_budget);
    QZ_RUN(bad_arguments_stop_the_motors_and_send_nothing);
    QZ_RUN(signing_rejects_unsigned_and_replayed_commands);
    QZ_RUN(a_signature_wrong_in_any_of_its_bytes_is_refused);
    QZ_RUN(unsigned_heartbeats_cannot_hold_off_the_failsafe);
    QZ_RUN(a_flood_of_unknown_parameter_sets_cannot_hide_the_failsafe);
    QZ_TEST_EXIT();
}
