/*
 * MAVLink 2 signing's timestamp rules through the node (qz_link_rx.c, qz_node.c): what survives a
 * restart, weak keys, a full stream table, the one-minute window of a new stream.
 */
#include "qz_node_test.h"

static Bench b;

static const uint8_t kKey[32] = {9, 8, 7, 6, 5, 4, 3, 2, 1, 0, 11, 12, 13, 14, 15, 16,
                                 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32};
static const uint64_t kNow10us = 30000000000ull;
static const uint64_t kSecond10us = 100000ull;

/* A board's store of the replay floor (in the SITL: a file; on a board: flash or backup RAM). */
typedef struct {
    uint64_t stored;
    int saves;
    bool fail;
} SignStore;

static SignStore sign_store;

static int load_sign(void *ctx, uint64_t *t)
{
    *t = ((SignStore *)ctx)->stored;
    return 0;
}

static int save_sign(void *ctx, uint64_t t)
{
    SignStore *s = ctx;
    if (s->fail) {
        return -1;
    }
    s->stored = t;
    s->saves++;
    return 0;
}

/* The paper-rate bench (10 Hz) with sign_store behind it. */
static void boot(uint64_t now_10us)
{
    const QzParamStore store = {&sign_store, bench_paper_rate_load, NULL, load_sign, save_sign};
    bench_init_store(&b, &store);
    QZ_CHECK(qz_node_set_signing_key(&b.node, kKey, now_10us) == QZ_OK);
}

static QzLinkStats stats(void)
{
    QzLinkStats s;
    QZ_CHECK(qz_node_link_stats(&b.node, &s) == QZ_OK);
    return s;
}

static void a_signed_arm_captured_before_a_restart_is_refused_after_it(void)
{
    memset(&sign_store, 0, sizeof sign_store);
    boot(kNow10us);
    bench_gcs_key(&b, kKey, kNow10us + 100u);
    bench_settle(&b);
    gcs_heartbeat(&b);
    gcs_manual(&b, 0);
    gcs_command(&b, MAV_CMD_COMPONENT_ARM_DISARM, 1, 0, 0, 0, 0, 0, 0);
    uint8_t captured[MAX_RX];
    size_t n = b.rx_len;
    memcpy(captured, b.rx, n);
    bench_tick(&b);
    QZ_CHECK(b.out.vehicle.armed);
    bench_run_linked(&b, 15); /* 1.5 s: the signed command's timestamp is saved within a second */
    QZ_CHECK(sign_store.saves >= 1 && sign_store.stored >= kNow10us + 100u);

    /* Restarted 5 s later with the same key: within the minute that lets a new stream in. */
    boot(kNow10us + 5u * kSecond10us + 15u * kSecond10us / 10u);
    bench_settle(&b);
    uint32_t replayed = stats().rx_replayed;
    bench_bytes(&b, captured, n);
    bench_tick(&b);
    QZ_CHECK(!b.out.vehicle.armed);
    QZ_CHECK(bench_ack(&b, MAV_CMD_COMPONENT_ARM_DISARM) == -1);
    QZ_CHECK(stats().rx_replayed == replayed + 3u); /* heartbeat, MANUAL_CONTROL, command */

    /* The ground's next frames, newer than anything stored, are accepted. */
    bench_gcs_key(&b, kKey, kNow10us + 60u * kSecond10us);
    bench_arm(&b);
    QZ_CHECK(b.out.vehicle.armed);
}

static void saves_of_the_timestamp_are_bounded(void)
{
    memset(&sign_store, 0, sizeof sign_store);
    boot(kNow10us);
    bench_gcs_key(&b, kKey, kNow10us + 100u);
    /* 60 s of heartbeats: the first frame, then every QZ_NODE_SIGN_SAVE_S. */
    bench_run_linked(&b, 600);
    QZ_CHECK(sign_store.saves >= 60 / QZ_NODE_SIGN_SAVE_S && sign_store.saves <= 60 / QZ_NODE_SIGN_SAVE_S + 1);
    /* A signed command every tick: at most one save a second. */
    int before = sign_store.saves;
    for (int k = 0; k < 100; k++) {
        gcs_heartbeat(&b);
        gcs_command(&b, MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0);
        bench_tick(&b);
    }
    QZ_CHECK(sign_store.saves - before >= 9 && sign_store.saves - before <= 11);
    /* A store that fails is said once, not every second. */
    sign_store.fail = true;
    int said = 0;
    for (int k = 0; k < 50; k++) {
        gcs_heartbeat(&b);
        gcs_command(&b, MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0);
        bench_tick(&b);
        said += bench_said(&b, "failed to save the timestamp");
    }
    QZ_CHECK(said == 1);
}

static void a_key_of_one_repeated_byte_is_refused(void)
{
    bench_init(&b);
    uint8_t weak[32];
    memset(weak, 0, sizeof weak);
    QZ_CHECK(qz_node_set_signing_key(&b.node, weak, kNow10us) == QZ_ERR_ARG);
    memset(weak, 0x5A, sizeof weak);
    QZ_CHECK(qz_node_set_signing_key(&b.node, weak, kNow10us) == QZ_ERR_ARG);
    QZ_CHECK(qz_node_set_signing_key(NULL, kKey, kNow10us) == QZ_ERR_ARG);
    /* Refused means unchanged: signing is still off, an unsigned command still works. */
    gcs_command(&b, MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0);
    bench_tick(&b);
    QZ_CHECK(bench_ack(&b, MAV_CMD_NAV_TAKEOFF) == MAV_RESULT_UNSUPPORTED);
    weak[31] ^= 1u; /* one byte apart is a key (weak, but no placeholder) */
    QZ_CHECK(qz_node_set_signing_key(&b.node, weak, kNow10us) == QZ_OK);
}

/* A signed TAKEOFF from ground component compid (answered UNSUPPORTED when it gets through). */
static bool signed_command_from(uint8_t compid, uint64_t t10us)
{
    mavlink_status_t st = {0};
    mavlink_signing_t sg = {0};
    memcpy(sg.secret_key, kKey, 32);
    sg.flags = MAVLINK_SIGNING_FLAG_SIGN_OUTGOING;
    sg.timestamp = t10us;
    st.signing = &sg;
    mavlink_message_t m;
    mavlink_msg_command_long_pack_status(GCS_SYSID, compid, &st, &m, NODE_SYSID, MAV_COMP_ID_AUTOPILOT1,
                                         MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 0);
    bench_send(&b, &m);
    bench_tick(&b);
    return bench_ack(&b, MAV_CMD_NAV_TAKEOFF) == MAV_RESULT_UNSUPPORTED;
}

static void a_full_stream_table_evicts_its_stalest_stream(void)
{
    memset(&sign_store, 0, sizeof sign_store);
    boot(kNow10us);
    /* 16 streams fill the table, one tick apart: compid 1 is the stalest. */
    for (uint8_t c = 1; c <= 16; c++) {
        QZ_CHECK(signed_command_from(c, kNow10us + c));
    }
    /* A 17th is let in (it used to be refused until a restart) ... */
    QZ_CHECK(signed_command_from(17, kNow10us + 100u));
    /* ... and compid 1's old frames cannot come back as a "new" stream in its place. */
    QZ_CHECK(!signed_command_from(1, kNow10us + 1u));
    QZ_CHECK(signed_command_from(1, kNow10us + 200u));
}

/* A stream not seen before is let in only within a minute of our clock (MAVLink's rule). */
static void a_new_stream_more_than_a_minute_old_is_refused(void)
{
    memset(&sign_store, 0, sizeof sign_store);
    boot(kNow10us);
    QZ_CHECK(!signed_command_from(40, kNow10us - 61u * kSecond10us));
    QZ_CHECK(signed_command_from(41, kNow10us - 59u * kSecond10us));
    /* Accepting a newer stream raises our clock: the floor of the minute moves with it. */
    QZ_CHECK(signed_command_from(42, kNow10us + 120u * kSecond10us));
    QZ_CHECK(!signed_command_from(43, kNow10us + 50u * kSecond10us));
}

int main(void)
{
    QZ_RUN(a_signed_arm_captured_before_a_restart_is_refused_after_it);
    QZ_RUN(saves_of_the_timestamp_are_bounded);
    QZ_RUN(a_key_of_one_repeated_byte_is_refused);
    QZ_RUN(a_full_stream_table_evicts_its_stalest_stream);
    QZ_RUN(a_new_stream_more_than_a_minute_old_is_refused);
    QZ_TEST_EXIT();
}
