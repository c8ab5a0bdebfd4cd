/* The firmware tick as a board flies it, for bench_m4 (see bench_m4.c): qz_node_step at 1 kHz in
 * STABILIZED, armed, with the ground's heartbeats and MANUAL_CONTROL, split by kind of tick. */
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "quetzal/qz.h"
#include "common/mavlink.h" /* generated into the build directory (tools/mavgen.py) */
#include "bench_m4.h"

/* ---------------------------------------------------------------- the firmware tick as flown */

/* The ground's frames, packed once (the node does not track sequence numbers). */
typedef struct {
    uint8_t b[MAVLINK_MAX_PACKET_LEN];
    uint16_t len;
} Frame;

static Frame frame_of(const mavlink_message_t *m)
{
    Frame f;
    f.len = mavlink_msg_to_send_buffer(f.b, m);
    return f;
}

static Frame command(mavlink_status_t *gcs, uint16_t cmd, float p1, float p2)
{
    mavlink_message_t m;
    mavlink_msg_command_long_pack_status(255, 190, gcs, &m, 1, MAV_COMP_ID_AUTOPILOT1, cmd, 0, p1, p2, 0.0f,
                                         0.0f, 0.0f, 0.0f, 0.0f);
    return frame_of(&m);
}

static Frame manual_control(mavlink_status_t *gcs, int16_t z)
{
    mavlink_message_t m;
    mavlink_msg_manual_control_pack_status(255, 190, gcs, &m, 1, 20, -10, z, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0);
    return frame_of(&m);
}

/* The port's parameter store: the defaults with the 1 kHz loop. */
static int load_params(void *ctx, float *values, size_t n)
{
    const QzParams *p = ctx;
    for (size_t i = 0; i < n; i++) {
        values[i] = p->value[i];
    }
    return (int)n;
}

static QzNode node;
static uint8_t tx[QZ_NODE_TX_MIN_CAPACITY];
static uint32_t seed = 12345u;
static uint64_t tpm = 1u; /* loop ticks per millisecond: 1 at 1 kHz, 8 at 8 kHz */

/* A level vehicle at rest with one count of noise per axis (a stuck gyro would be a fault). */
static void imu_at_rest(QzNodeInputs *ni)
{
    seed = seed * 1664525u + 1013904223u;
    uint32_t r = seed >> 16;
    ni->gyro_counts[0] = (uint16_t)(418u + (r & 1u)); /* 1.35 V = zero rate at 418.5 counts */
    ni->gyro_counts[1] = (uint16_t)(418u + ((r >> 1) & 1u));
    ni->gyro_counts[2] = (uint16_t)(418u + ((r >> 2) & 1u));
    ni->acc_counts[0] = (uint16_t)(511u + ((r >> 3) & 1u)); /* 0 g at 511.5 counts */
    ni->acc_counts[1] = (uint16_t)(511u + ((r >> 4) & 1u));
    ni->acc_counts[2] = 418u;                               /* -1 g on z: FRD at rest */
}

static QzNodeInputs inputs(uint64_t tick, const Frame *rx)
{
    QzNodeInputs ni = {.time_us = 1000u * tick / tpm, .battery_v = 11.1f, .battery_a = 1.0f,
                       .rx = rx != NULL ? rx->b : NULL, .rx_len = rx != NULL ? rx->len : 0u,
                       .tx = tx, .tx_capacity = sizeof tx};
    imu_at_rest(&ni);
    return ni;
}

/* Ticks of one class: no rx and nothing sent, telemetry only, a frame received only, both. */
typedef struct {
    double insn;
    uint32_t ticks, messages;
} TickClass;

enum { QUIET, TELEMETRY, RX, RX_TELEMETRY, CLASSES };
enum { WARMUP = 10500, WINDOW = 3000, MC_PHASE = 7 };

static double mean(const TickClass *c) { return c->ticks > 0u ? c->insn / c->ticks : 0.0; }

/* What the ground sends. */
typedef struct {
    Frame hb, calibrate, stabilized, arm, stick_low, stick;
} Ground;

/* Outside the measured window: the gyro calibrated at rest (which restarts the estimator), the
 * estimate converged (2 tau_acc), STABILIZED set, armed on a 1 s boundary so that the heartbeat
 * falls due with the other streams, the throttle raised; the ground sends MANUAL_CONTROL at 50 Hz
 * and a heartbeat at 1 Hz throughout. True when the vehicle flies STABILIZED at the end. */
static bool warm_up(const Ground *g, uint64_t *t)
{
    QzNodeOutputs no;
    for (; *t <= WARMUP * tpm; (*t)++) {
        uint64_t i = *t, ms = i / tpm;
        const bool on_ms = i % tpm == 0u; /* the ground's frames arrive on millisecond ticks */
        const Frame *rx = !on_ms                  ? NULL
                          : ms % 1000u == 500u    ? &g->hb
                          : ms == 10u             ? &g->calibrate
                          : ms == 10000u          ? &g->stabilized
                          : ms == 10001u          ? &g->arm
                          : ms % 20u == MC_PHASE  ? (ms < 10100u ? &g->stick_low : &g->stick)
                                                  : NULL;
        QzNodeInputs ni = inputs(i, rx);
        qz_node_step(&node, &ni, &no);
    }
    bool flying = no.vehicle.armed && no.vehicle.control.mode == QZ_FLIGHT_STABILIZED;
    if (!flying) {
        printf("bench_m4: NOT flying STABILIZED after the warm-up (armed %d, mode %u, flags 0x%x): the "
               "figures below are not the flight case\n",
               (int)no.vehicle.armed, (unsigned)no.vehicle.control.mode, (unsigned)no.vehicle.flags);
    }
    return flying;
}

/* The window: 3 s of 1 kHz ticks, each timed on its own; the rx phase is not the telemetry's, as
 * the ground's clock is not the vehicle's. Not inlined: callgrind --toggle-collect=fly_window. */
__attribute__((noinline)) static double fly_window(const Ground *g, uint64_t *t, TickClass cls[CLASSES],
                                                   double *worst_seen)
{
    double total = 0.0;
    QzNodeOutputs no;
    QzLinkStats s0, s1;
    for (uint64_t end = *t + WINDOW * tpm; *t < end; (*t)++) {
        const uint64_t ms = *t / tpm;
        const Frame *rx = *t % tpm != 0u      ? NULL
                          : ms % 1000u == 500u ? &g->hb
                          : ms % 20u == MC_PHASE ? &g->stick
                                                 : NULL;
        QzNodeInputs ni = inputs(*t, rx);
        qz_node_link_stats(&node, &s0);
        uint32_t c0 = bench_now();
        qz_node_step(&node, &ni, &no);
        uint32_t c1 = bench_now();
        qz_node_link_stats(&node, &s1);
        /* One count either way per tick; over thousands of ticks the rounding averages out. */
        double d = bench_per_count * (double)bench_elapsed(c0, c1);
        TickClass *tc = &cls[(rx != NULL ? RX : QUIET) + (no.tx_len > 0u ? TELEMETRY : QUIET)];
        tc->insn += d;
        tc->ticks++;
        tc->messages += s1.tx_messages - s0.tx_messages;
        total += d;
        *worst_seen = d > *worst_seen ? d : *worst_seen;
    }
    return total / (double)(WINDOW * tpm);
}

/* A 1 s boundary (once every stream fell due there together; they are staggered by 1 ms now)
 * with a MANUAL_CONTROL received. */
static double worst_tick(const Ground *g, uint64_t *t, uint32_t *messages, size_t *bytes)
{
    QzNodeOutputs no;
    while (*t % 1000u != 1u) { /* the ground keeps its stream (a silence would be a failsafe) */
        const uint64_t ms = *t / tpm;
        const Frame *rx = *t % tpm != 0u ? NULL : ms % 1000u == 500u ? &g->hb : ms % 20u == MC_PHASE ? &g->stick : NULL;
        QzNodeInputs ni = inputs((*t)++, rx);
        qz_node_step(&node, &ni, &no);
    }
    QzNodeInputs ni = inputs((*t)++, &g->stick);
    QzLinkStats s0, s1;
    qz_node_link_stats(&node, &s0);
    uint32_t c0 = bench_now();
    qz_node_step(&node, &ni, &no);
    uint32_t c1 = bench_now();
    qz_node_link_stats(&node, &s1);
    *messages = s1.tx_messages - s0.tx_messages;
    *bytes = no.tx_len;
    return bench_per_count * (double)bench_elapsed(c0, c1);
}

/* The vehicle tick alone, on a copy of the flying vehicle. */
static double vehicle_alone(uint64_t *t)
{
    static QzVehicle v;
    v = node.vehicle;
    QzVehicleInputs vin = {.arm = true, .throttle = 0.4f, .mode = QZ_FLIGHT_STABILIZED,
                           .stick = {-0.01f, -0.02f, 0.0f}, .link_ok = true, .battery_v = 11.1f,
                           .gyro_calibrated = true};
    QzVehicleOutputs vo = {0};
    double insn_sum = 0.0;
    for (int i = 0; i < N; i++) {
        QzNodeInputs ni = inputs((*t)++, NULL);
        vin.time_us = ni.time_us;
        for (int j = 0; j < 3; j++) {
            vin.gyro_counts[j] = ni.gyro_counts[j];
            vin.acc_counts[j] = ni.acc_counts[j];
        }
        uint32_t c0 = bench_now();
        qz_step(&v, &vin, &vo);
        insn_sum += bench_per_count * (double)bench_elapsed(c0, bench_now());
    }
    if (vo.control.mode != QZ_FLIGHT_STABILIZED || !vo.armed) {
        printf("bench_m4: the copied vehicle did not fly STABILIZED (mode %u)\n", (unsigned)vo.control.mode);
    }
    return insn_sum / N;
}

/* A fresh node at rate_hz with both dividers, and the ground's frames packed once. */
static bool node_at(float rate_hz, float divider, Ground *g)
{
    static QzParams params;
    qz_params_defaults(&params);
    const char *names[3] = {"IMU_RATE", "EST_RATE_DIV", "CTL_RATE_DIV"};
    const float values[3] = {rate_hz, divider, divider};
    for (int i = 0; i < 3; i++) {
        int k = qz_params_find(names[i]);
        if (k < 0 || qz_params_set(&params, (size_t)k, values[i]) != QZ_OK) {
            printf("bench_m4: cannot set %s to %g\n", names[i], (double)values[i]);
            return false;
        }
    }
    QzParamStore store = {&params, load_params, NULL, NULL, NULL};
    qz_node_init(&node, &store, 1);
    tpm = (uint64_t)(rate_hz / 1000.0f + 0.5f);
    mavlink_status_t gcs = {0};
    mavlink_message_t m;
    mavlink_msg_heartbeat_pack_status(255, 190, &gcs, &m, MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0,
                                      MAV_STATE_ACTIVE);
    g->hb = frame_of(&m);
    g->calibrate = command(&gcs, MAV_CMD_PREFLIGHT_CALIBRATION, 1.0f, 0.0f);
    g->stabilized = command(&gcs, MAV_CMD_DO_SET_MODE, (float)MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                            (float)QZ_FLIGHT_STABILIZED);
    g->arm = command(&gcs, MAV_CMD_COMPONENT_ARM_DISARM, 1.0f, 0.0f);
    g->stick_low = manual_control(&gcs, 0);
    g->stick = manual_control(&gcs, 400);
    return true;
}

/* Betaflight's reference point: an 8 kHz loop, here with the estimator and the controller at
 * 1 kHz (EST_RATE_DIV = CTL_RATE_DIV = 8); the share of a 168 MHz Cortex-M4 counts one cycle per
 * instruction (loads, branches and VDIV take more, so it is a lower bound). */
static void bench_8khz(void)
{
    Ground g;
    if (!node_at(8000.0f, 8.0f, &g)) {
        return;
    }
    uint64_t t = 1u;
    bool flying = warm_up(&g, &t);
    TickClass cls[CLASSES] = {{0}};
    double worst_seen = 0.0;
    double tick_mean = fly_window(&g, &t, cls, &worst_seen);
    printf("the same at 8 kHz with the estimator and controller every 8th tick (IMU_RATE 8000,\n"
           "EST_RATE_DIV 8, CTL_RATE_DIV 8), %u ticks:\n", (unsigned)(WINDOW * tpm));
    printf("  mean per tick             %7.0f%s  (%.1f %% of a 168 MHz Cortex-M4 at 1 instruction a cycle)\n",
           tick_mean, flying ? "" : "  (NOT the flight case)", tick_mean * 8000.0 / 168e6 * 100.0);
    printf("  worst tick in the window  %7.0f\n", worst_seen);
}

int bench_flight(void)
{
    Ground g;
    if (!node_at(1000.0f, 1.0f, &g)) {
        return 1;
    }

    uint64_t t = 1u;
    bool flying = warm_up(&g, &t);
    TickClass cls[CLASSES] = {{0}};
    double worst_seen = 0.0;
    double tick_mean = fly_window(&g, &t, cls, &worst_seen);
    uint32_t worst_messages;
    size_t worst_bytes;
    double worst = worst_tick(&g, &t, &worst_messages, &worst_bytes);
    double step_insn = vehicle_alone(&t);

    const TickClass *q = &cls[QUIET], *tm = &cls[TELEMETRY], *rx = &cls[RX];
    printf("the firmware tick (qz_node_step) at 1 kHz, STABILIZED, armed: IMU_RATE 1000, default SR_* rates,\n"
           "MANUAL_CONTROL at 50 Hz and a GCS HEARTBEAT at 1 Hz, %u ticks (issue 7: <= 4000 per tick):\n",
           (unsigned)WINDOW);
    printf("  mean per tick             %7.0f%s\n", tick_mean, flying ? "" : "  (NOT the flight case)");
    printf("  1 s boundary + rx tick    %7.0f  (one MANUAL_CONTROL in; %u messages, %u bytes out)\n",
           worst, (unsigned)worst_messages, (unsigned)worst_bytes);
    printf("  worst tick in the window  %7.0f\n", worst_seen);
    printf("  qz_step alone             %7.0f  (estimator, supervisor, STABILIZED control, mixer, ESC)\n",
           step_insn);
    printf("  quiet tick                %7.0f  (%u ticks: no rx, no telemetry due)\n", mean(q), (unsigned)q->ticks);
    printf("  telemetry tick            %7.0f  (%u ticks, %.2f messages each)\n", mean(tm), (unsigned)tm->ticks,
           tm->ticks > 0u ? (double)tm->messages / tm->ticks : 0.0);
    printf("  rx tick                   %7.0f  (%u ticks with a 23-byte MANUAL_CONTROL or a heartbeat: "
           "%+.0f over a quiet tick)\n",
           mean(rx), (unsigned)rx->ticks, mean(rx) - mean(q));
    if (cls[RX_TELEMETRY].ticks > 0u) {
        printf("  rx + telemetry tick       %7.0f  (%u ticks)\n", mean(&cls[RX_TELEMETRY]),
               (unsigned)cls[RX_TELEMETRY].ticks);
    }
    bench_8khz();
    return 0;
}

