/*
 * A ground station in a test: builds MAVLink frames with the generated helpers (pack_status on
 * its own status, signed when given a key), feeds them to qz_node_step at the node's loop rate
 * (bench_init: the paper's 10 Hz, from a store that says IMU_RATE 10), and
 * frames what the node sends back with the library's re-entrant parser, checking the signature
 * of every frame when the bench holds a key. Shared by the test_node*.c programs.
 */
#ifndef QZ_NODE_TEST_H
#define QZ_NODE_TEST_H

#include <string.h>

#include "common/mavlink.h"
#include "qz_test.h"
#include "quetzal/qz_node.h"

enum { GCS_SYSID = 255, GCS_COMPID = MAV_COMP_ID_MISSIONPLANNER, NODE_SYSID = 1, MAX_RX = 8192,
       MAX_TX = 4096, MAX_FRAMES = 256, MAX_DATAGRAMS = 64 };

typedef struct {
    QzNode node;
    uint64_t t_us;                 /* time of the next tick */
    uint64_t dt_us;
    uint16_t gyro_counts[3], acc_counts[3];
    float battery_v, battery_a;
    uint8_t rx[MAX_RX];
    size_t rx_len;
    bool datagrams;                /* each bench_send / bench_bytes is one datagram (UDP), not stream bytes */
    size_t datagram_end[MAX_DATAGRAMS]; /* where each datagram of rx ends */
    size_t n_datagrams;
    uint8_t tx[MAX_TX];
    size_t tx_capacity;
    QzNodeOutputs out;
    QzStatus status;
    /* the ground's side */
    mavlink_status_t gcs_tx;
    mavlink_signing_t gcs_signing;
    bool gcs_signs;
    mavlink_message_t frames[MAX_FRAMES]; /* decoded from the last tick's tx */
    int n_frames;
    int bad_frames;                /* CRC or signature failures in the node's output */
    mavlink_status_t gcs_rx;
    mavlink_message_t gcs_rx_work;
    bool settled;                  /* bench_settle has run */
    bool no_dither;                /* exact constant gyro counts (the supervisor calls them stuck) */
} Bench;

/* Counts of the default gyro at zero rate, and of the default accelerometer level at rest. */
static inline uint16_t bench_gyro_counts(float rate_dps)
{
    return (uint16_t)lroundf((1.35f + 0.002f * rate_dps) / 3.3f * 1023.0f);
}
static inline uint16_t bench_acc_counts(float f_mps2)
{
    return (uint16_t)lroundf((1.65f + 0.3f / 9.80665f * f_mps2) / 3.3f * 1023.0f);
}

/* Ticks at the loop rate the node runs (its IMU_RATE, as its store left it). */
static inline void bench_init_store(Bench *b, const QzParamStore *store)
{
    memset(b, 0, sizeof *b);
    QZ_CHECK(qz_node_init(&b->node, store, NODE_SYSID) == QZ_OK);
    b->dt_us = (uint64_t)lroundf(1e6f / b->node.vehicle.settings.imu_rate_hz);
    for (int i = 0; i < 3; i++) {
        b->gyro_counts[i] = bench_gyro_counts(0.0f);
        b->acc_counts[i] = bench_acc_counts(i == 2 ? -9.80665f : 0.0f);
    }
    b->battery_v = 11.1f;
    b->battery_a = 2.5f;
    b->tx_capacity = MAX_TX;
    b->gcs_rx.parse_state = MAVLINK_PARSE_STATE_IDLE;
}

/* A board whose saved set is the defaults but for the paper's 10 Hz loop: most node tests count
 * ticks of its 100 ms period (test_node_rate.c runs the default 1 kHz loop). */
static inline int bench_paper_rate_load(void *ctx, float *values, size_t n)
{
    (void)ctx;
    QzParams p;
    qz_params_defaults(&p);
    for (size_t i = 0; i < n; i++) {
        values[i] = p.value[i];
    }
    int rate = qz_params_find("IMU_RATE");
    if (rate >= 0 && (size_t)rate < n) {
        values[rate] = 10.0f;
    }
    return (int)n;
}

static inline void bench_init(Bench *b)
{
    const QzParamStore paper_rate = {NULL, bench_paper_rate_load, NULL, NULL, NULL};
    bench_init_store(b, &paper_rate);
}

/* The ground signs its frames with this key from now on (NULL: unsigned). */
static inline void bench_gcs_key(Bench *b, const uint8_t *key, uint64_t timestamp_10us)
{
    memset(&b->gcs_signing, 0, sizeof b->gcs_signing);
    b->gcs_signs = key != NULL;
    if (key != NULL) {
        memcpy(b->gcs_signing.secret_key, key, 32);
        b->gcs_signing.flags = MAVLINK_SIGNING_FLAG_SIGN_OUTGOING;
        b->gcs_signing.timestamp = timestamp_10us;
    }
    b->gcs_tx.signing = b->gcs_signs ? &b->gcs_signing : NULL;
}

/* Appends bytes to the next tick's rx (one datagram of them when b->datagrams). */
static inline void bench_bytes(Bench *b, const uint8_t *bytes, size_t n);

/* Appends the frame just packed into *msg to the next tick's rx. */
static inline void bench_send(Bench *b, const mavlink_message_t *msg)
{
    uint8_t buf[MAVLINK_MAX_PACKET_LEN];
    uint16_t n = mavlink_msg_to_send_buffer(buf, msg);
    bench_bytes(b, buf, n);
}

static inline void bench_bytes(Bench *b, const uint8_t *bytes, size_t n)
{
    QZ_CHECK(b->rx_len + n <= MAX_RX);
    if (b->rx_len + n <= MAX_RX) {
        memcpy(b->rx + b->rx_len, bytes, n);
        b->rx_len += n;
    }
    if (b->datagrams) {
        QZ_CHECK(b->n_datagrams < MAX_DATAGRAMS);
        if (b->n_datagrams < MAX_DATAGRAMS) {
            b->datagram_end[b->n_datagrams++] = b->rx_len;
        }
    }
}

static inline void gcs_heartbeat(Bench *b)
{
    mavlink_message_t m;
    b->gcs_tx.signing = b->gcs_signs ? &b->gcs_signing : NULL;
    mavlink_msg_heartbeat_pack_status(GCS_SYSID, GCS_COMPID, &b->gcs_tx, &m, MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID,
                                      0, 0, MAV_STATE_ACTIVE);
    bench_send(b, &m);
}

static inline void gcs_manual(Bench *b, int16_t z)
{
    mavlink_message_t m;
    mavlink_msg_manual_control_pack_status(GCS_SYSID, GCS_COMPID, &b->gcs_tx, &m, NODE_SYSID, 0, 0, z, 0, 0,
                                           0, 0, 0, 0, 0, 0, 0, 0, 0, 0);
    bench_send(b, &m);
}

static inline void gcs_command(Bench *b, uint16_t command, float p1, float p2, float p3, float p4, float p5,
                               float p6, float p7)
{
    mavlink_message_t m;
    mavlink_msg_command_long_pack_status(GCS_SYSID, GCS_COMPID, &b->gcs_tx, &m, NODE_SYSID, MAV_COMP_ID_AUTOPILOT1,
                                         command, 0, p1, p2, p3, p4, p5, p6, p7);
    bench_send(b, &m);
}

static inline void gcs_param_set(Bench *b, const char *name, float value)
{
    char id[16] = {0};
    strncpy(id, name, sizeof id);
    mavlink_message_t m;
    mavlink_msg_param_set_pack_status(GCS_SYSID, GCS_COMPID, &b->gcs_tx, &m, NODE_SYSID, MAV_COMP_ID_AUTOPILOT1,
                                      id, value, MAV_PARAM_TYPE_REAL32);
    bench_send(b, &m);
}

/* One tick with what was queued; the output frames land in b->frames. */
static inline void bench_tick(Bench *b)
{
    QzNodeInputs in;
    memset(&in, 0, sizeof in);
    in.time_us = b->t_us;
    memcpy(in.gyro_counts, b->gyro_counts, sizeof in.gyro_counts);
    /* A live gyro's noise: one count on x every other tick (frozen counts are a sensor fault). */
    if (!b->no_dither) {
        in.gyro_counts[0] = (uint16_t)(in.gyro_counts[0] + ((b->t_us / b->dt_us) & 1u));
    }
    memcpy(in.acc_counts, b->acc_counts, sizeof in.acc_counts);
    in.battery_v = b->battery_v;
    in.battery_a = b->battery_a;
    QzDatagram dgrams[MAX_DATAGRAMS];
    if (b->datagrams) {
        for (size_t d = 0; d < b->n_datagrams; d++) {
            size_t start = d == 0 ? 0u : b->datagram_end[d - 1];
            dgrams[d] = (QzDatagram){b->rx + start, b->datagram_end[d] - start};
        }
        in.rx_datagrams = b->n_datagrams > 0 ? dgrams : NULL;
        in.rx_datagram_count = b->n_datagrams;
    } else {
        in.rx = b->rx_len > 0 ? b->rx : NULL;
        in.rx_len = b->rx_len;
    }
    in.tx = b->tx;
    in.tx_capacity = b->tx_capacity;
    b->status = qz_node_step(&b->node, &in, &b->out);
    QZ_CHECK(b->out.tx_len <= b->tx_capacity);
    b->rx_len = 0;
    b->n_datagrams = 0;
    b->t_us += b->dt_us;
    b->n_frames = 0;
    for (size_t i = 0; i < b->out.tx_len && i < MAX_TX; i++) {
        mavlink_message_t *dst = &b->frames[b->n_frames < MAX_FRAMES ? b->n_frames : MAX_FRAMES - 1];
        uint8_t r = mavlink_frame_char_buffer(&b->gcs_rx_work, &b->gcs_rx, b->tx[i], dst, NULL);
        if (r == MAVLINK_FRAMING_OK) {
            b->n_frames += b->n_frames < MAX_FRAMES ? 1 : 0;
        } else if (r != MAVLINK_FRAMING_INCOMPLETE) {
            b->bad_frames++;
        }
    }
    /* Every tick's output is whole frames: nothing left half-parsed. */
    QZ_CHECK(b->gcs_rx.parse_state == MAVLINK_PARSE_STATE_IDLE || b->out.tx_len == 0);
}

/* The i-th frame of message id msgid in the last tick's output (NULL if fewer). */
static inline const mavlink_message_t *bench_find(const Bench *b, uint32_t msgid, int i)
{
    for (int k = 0; k < b->n_frames; k++) {
        if (b->frames[k].msgid == msgid && i-- == 0) {
            return &b->frames[k];
        }
    }
    return NULL;
}

static inline int bench_count(const Bench *b, uint32_t msgid)
{
    int n = 0;
    for (int k = 0; k < b->n_frames; k++) {
        n += b->frames[k].msgid == msgid;
    }
    return n;
}

/* The last COMMAND_ACK for a command in the last tick (result, or -1 when none). */
static inline int bench_ack(const Bench *b, uint16_t command)
{
    int result = -1;
    for (int k = 0; k < b->n_frames; k++) {
        if (b->frames[k].msgid == MAVLINK_MSG_ID_COMMAND_ACK) {
            /* decode (memcpy), not the getters: frames[] is packed, so fields may be unaligned */
            mavlink_command_ack_t ack;
            mavlink_msg_command_ack_decode(&b->frames[k], &ack);
            if (ack.command == command) {
                result = ack.result;
            }
        }
    }
    return result;
}

/* How many STATUSTEXTs of the last tick contain `needle`. */
static inline int bench_count_said(const Bench *b, const char *needle)
{
    int n = 0;
    for (int k = 0; k < b->n_frames; k++) {
        if (b->frames[k].msgid == MAVLINK_MSG_ID_STATUSTEXT) {
            mavlink_statustext_t st;
            mavlink_msg_statustext_decode(&b->frames[k], &st);
            char text[51];
            memcpy(text, st.text, 50);
            text[50] = '\0';
            n += strstr(text, needle) != NULL;
        }
    }
    return n;
}

/* True when a STATUSTEXT of the last tick contains `needle`. */
static inline bool bench_said(const Bench *b, const char *needle) { return bench_count_said(b, needle) > 0; }

/* Ticks with a ground heartbeat each, so the link stays up. */
static inline void bench_run_linked(Bench *b, int ticks)
{
    for (int k = 0; k < ticks; k++) {
        gcs_heartbeat(b);
        bench_tick(b);
    }
}

/* Still and linked until the supervisor's arming checks can pass: the estimator converged
 * (2 tau_acc = 6 s) and the gyro bias found at rest. Once per bench. */
static inline void bench_settle(Bench *b)
{
    if (!b->settled) {
        bench_run_linked(b, (int)(7000000u / b->dt_us)); /* 7 s at any loop rate */
        b->settled = true;
    }
}

/* Settled, linked, at zero throttle, the ARM command, and the tick that answers it. */
static inline void bench_arm(Bench *b)
{
    bench_settle(b);
    gcs_heartbeat(b);
    gcs_manual(b, 0);
    gcs_command(b, MAV_CMD_COMPONENT_ARM_DISARM, 1, 0, 0, 0, 0, 0, 0);
    bench_tick(b);
}

#endif
