/*
 * Framing through the node (qz_link_frame.c): no prefix of garbage hides a frame behind it, on a
 * byte stream or in datagrams. The attack that started it: the two bytes FD FF (a frame start
 * claiming a 255-byte payload) sent just before a KILL made the old parser swallow the KILL.
 */
#include "qz_node_test.h"

static Bench b;

static void kill_command(Bench *bench)
{
    gcs_command(bench, MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196, 0, 0, 0, 0, 0); /* forced: a kill */
}

/* A whole, valid header: FILE_TRANSFER_PROTOCOL (id 110, payload up to 254 bytes) claiming 254,
 * so every check that can be made before its CRC passes and it swallows what follows. */
static const uint8_t kLongHeader[10] = {MAVLINK_STX, 254, 0, 0, 7, GCS_SYSID, GCS_COMPID, 110, 0, 0};

static void two_bytes_before_a_kill_do_not_cancel_it_on_a_stream(void)
{
    static const uint8_t fd_ff[2] = {MAVLINK_STX, 0xFF};
    /* In one tick's bytes, and with the two bytes a tick before the KILL. */
    for (int split = 0; split < 2; split++) {
        bench_init(&b);
        bench_arm(&b);
        QZ_CHECK(b.out.vehicle.armed);
        bench_bytes(&b, fd_ff, sizeof fd_ff);
        if (split) {
            bench_tick(&b);
        }
        kill_command(&b);
        bench_tick(&b);
        QZ_CHECK(!b.out.vehicle.armed);
    }
}

static void two_bytes_before_a_kill_do_not_cancel_it_in_datagrams(void)
{
    static const uint8_t fd_ff[2] = {MAVLINK_STX, 0xFF};
    bench_init(&b);
    b.datagrams = true;
    bench_arm(&b);
    QZ_CHECK(b.out.vehicle.armed);
    bench_bytes(&b, fd_ff, sizeof fd_ff);
    kill_command(&b);
    bench_tick(&b);
    QZ_CHECK(!b.out.vehicle.armed);
}

static void a_long_false_frame_in_a_datagram_ends_with_it(void)
{
    bench_init(&b);
    b.datagrams = true;
    bench_arm(&b);
    bench_bytes(&b, kLongHeader, sizeof kLongHeader); /* one datagram ... */
    kill_command(&b);                                  /* ... and the KILL in the next */
    bench_tick(&b);
    QZ_CHECK(!b.out.vehicle.armed);
    /* Garbage and the KILL in one datagram: the false frame runs past its end, so is no frame. */
    bench_init(&b);
    b.datagrams = true;
    bench_arm(&b);
    uint8_t dgram[MAVLINK_MAX_PACKET_LEN + sizeof kLongHeader];
    memcpy(dgram, kLongHeader, sizeof kLongHeader);
    b.datagrams = false;
    kill_command(&b); /* packed into rx as stream bytes, then moved into the datagram */
    size_t n = b.rx_len;
    memcpy(dgram + sizeof kLongHeader, b.rx, n);
    b.rx_len = 0;
    b.datagrams = true;
    bench_bytes(&b, dgram, sizeof kLongHeader + n);
    bench_tick(&b);
    QZ_CHECK(!b.out.vehicle.armed);
}

/* On a stream a false frame is held until it fails its CRC or the line has been quiet for
 * QZ_LINK_FRAME_IDLE_US: at the default 1 kHz loop, the KILL acts within 50 ms of silence. */
static void a_long_false_frame_on_a_quiet_stream_delays_a_kill_at_most_the_idle_time(void)
{
    bench_init_store(&b, NULL);
    QZ_CHECK(b.dt_us == 1000u);
    bench_arm(&b);
    QZ_CHECK(b.out.vehicle.armed);
    bench_bytes(&b, kLongHeader, sizeof kLongHeader);
    kill_command(&b);
    bench_tick(&b);
    int ticks = 1;
    while (b.out.vehicle.armed && ticks < 200) {
        bench_tick(&b);
        ticks++;
    }
    QZ_CHECK(!b.out.vehicle.armed);
    QZ_CHECK(ticks <= (int)(QZ_LINK_FRAME_IDLE_US / 1000u) + 1);
}

/* The ground keeps talking (a heartbeat every tick): no quiet, but the false frame's 254 bytes
 * arrive within a few ticks, fail the CRC, and the KILL among them is found. */
static void a_long_false_frame_on_a_busy_stream_fails_its_crc_and_frees_the_kill(void)
{
    bench_init_store(&b, NULL);
    bench_arm(&b);
    QZ_CHECK(b.out.vehicle.armed);
    bench_bytes(&b, kLongHeader, sizeof kLongHeader);
    kill_command(&b);
    bench_tick(&b);
    int ticks = 1;
    while (b.out.vehicle.armed && ticks < 200) {
        gcs_heartbeat(&b);
        bench_tick(&b);
        ticks++;
    }
    QZ_CHECK(!b.out.vehicle.armed);
    QZ_CHECK(ticks <= 14); /* 21-byte heartbeats: 254 + 2 bytes within 13 ticks */
}

/* The parameter whose PARAM_VALUE answers a PARAM_REQUEST_READ by index, -1 when none. */
static int param_value_index(const Bench *bench)
{
    const mavlink_message_t *m = bench_find(bench, MAVLINK_MSG_ID_PARAM_VALUE, 0);
    if (m == NULL) {
        return -1;
    }
    mavlink_param_value_t v;
    mavlink_msg_param_value_decode(m, &v);
    return v.param_index;
}

static void request_read(Bench *bench, int16_t index)
{
    mavlink_message_t m;
    const char id[16] = {0}; /* the packer copies all 16 bytes */
    mavlink_msg_param_request_read_pack_status(GCS_SYSID, GCS_COMPID, &bench->gcs_tx, &m, NODE_SYSID,
                                               MAV_COMP_ID_AUTOPILOT1, id, index);
    bench_send(bench, &m);
}

/* Random garbage rich in start bytes and in valid-looking headers, then one frame: the frame is
 * answered, in the same tick in a datagram, and by the next (quiet) tick on a stream. */
static void every_frame_after_random_garbage_is_found(void)
{
    unsigned seed = 2026u;
    int found[2] = {0, 0};
    const int trials = 150;
    for (int mode = 0; mode < 2; mode++) {
        bench_init(&b);
        for (int k = 0; k < trials; k++) {
            uint8_t g[320];
            size_t n = (size_t)qz_test_uniform(&seed, 0.0f, (float)sizeof g);
            for (size_t i = 0; i < n; i++) {
                float u = qz_test_uniform(&seed, 0.0f, 1.0f);
                g[i] = u < 0.1f ? MAVLINK_STX : u < 0.15f ? MAVLINK_STX_MAVLINK1
                                                            : (uint8_t)qz_test_uniform(&seed, 0.0f, 256.0f);
            }
            if (n >= sizeof kLongHeader && qz_test_uniform(&seed, 0.0f, 1.0f) < 0.3f) {
                size_t at = (size_t)qz_test_uniform(&seed, 0.0f, (float)(n - sizeof kLongHeader));
                memcpy(g + at, kLongHeader, sizeof kLongHeader);
                g[at + 1] = (uint8_t)qz_test_uniform(&seed, 1.0f, 255.0f);
            }
            int16_t index = (int16_t)(k % (int)qz_params_count());
            /* The garbage and the frame as one run of bytes: one datagram, or stream bytes. */
            b.datagrams = false;
            bench_bytes(&b, g, n);
            request_read(&b, index);
            if (mode == 1) {
                uint8_t all[sizeof g + MAVLINK_MAX_PACKET_LEN];
                size_t len = b.rx_len;
                memcpy(all, b.rx, len);
                b.rx_len = 0;
                b.datagrams = true;
                bench_bytes(&b, all, len);
            }
            bench_tick(&b);
            int got = param_value_index(&b);
            if (got < 0 && mode == 0) {
                bench_tick(&b); /* a quiet tick (100 ms) ends a held false frame */
                got = param_value_index(&b);
            }
            found[mode] += got == index;
        }
    }
    QZ_CHECK(found[0] == trials);
    QZ_CHECK(found[1] == trials);
}

/* A frame whose CRC is wrong is dropped and counted; the frame right behind it is read. */
static void a_bad_crc_is_counted_and_the_next_frame_read(void)
{
    bench_init(&b);
    request_read(&b, 3);
    b.rx[b.rx_len - 1] ^= 0x5Au;
    request_read(&b, 5);
    bench_tick(&b);
    QZ_CHECK(param_value_index(&b) == 5);
    QzLinkStats s;
    QZ_CHECK(qz_node_link_stats(&b.node, &s) == QZ_OK);
    QZ_CHECK(s.rx_crc_errors == 1u && s.rx_messages == 1u);
}

int main(void)
{
    QZ_RUN(two_bytes_before_a_kill_do_not_cancel_it_on_a_stream);
    QZ_RUN(two_bytes_before_a_kill_do_not_cancel_it_in_datagrams);
    QZ_RUN(a_long_false_frame_in_a_datagram_ends_with_it);
    QZ_RUN(a_long_false_frame_on_a_quiet_stream_delays_a_kill_at_most_the_idle_time);
    QZ_RUN(a_long_false_frame_on_a_busy_stream_fails_its_crc_and_frees_the_kill);
    QZ_RUN(every_frame_after_random_garbage_is_found);
    QZ_RUN(a_bad_crc_is_counted_and_the_next_frame_read);
    QZ_TEST_EXIT();
}
