/*
 * Instructions per call of the core's hot functions on the emulated Cortex-M4F.
 *
 * QEMU does not model the cycle counter, but with `-icount shift=0` its virtual clock advances
 * exactly 1 ns per instruction, and SysTick (clocked from the 25 MHz MPS2 system clock) counts
 * virtual time: one SysTick count is 40 instructions. Each function runs N times between two
 * SysTick reads; a loop of a known instruction count calibrates the factor, so the printed
 * figures are instructions, not guesses. Run: run-qemu.sh --icount build/arm/bench_m4.
 */
#include <stdint.h>
#include <stdio.h>

#include "quetzal/qz.h"
#include "common/mavlink.h" /* generated into the build directory (tools/mavgen.py) */

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

enum { N = 2000 };

static uint32_t now(void) { return SYST_CVR; } /* counts down */

static void start_systick(void)
{
    SYST_RVR = 0x00FFFFFFu;
    SYST_CVR = 0u;
    SYST_CSR = 5u; /* enable, processor clock, no interrupt */
}

static uint32_t elapsed(uint32_t t0, uint32_t t1) { return (t0 - t1) & 0x00FFFFFFu; }

/* A loop of exactly 4 instructions per iteration (subs, nop, nop, bne) after the setup. */
static void known_loop(uint32_t n)
{
    __asm volatile("1: subs %0, %0, #1\n nop\n nop\n bne 1b\n" : "+r"(n) : : "cc");
}

static volatile float sink;

int main(void)
{
    start_systick();
    uint32_t t0 = now();
    known_loop(100000u);
    uint32_t t1 = now();
    double per_count = 400000.0 / (double)elapsed(t0, t1); /* instructions per SysTick count */
    printf("calibration: %.2f instructions per SysTick count (expect 40 with -icount shift=0)\n", per_count);

    QzAhrsSettings as = qz_ahrs_default_settings();
    QzAhrs ahrs;
    qz_ahrs_init(&ahrs, &as, 0.001f);
    QzVec3 g = {0.01f, -0.02f, 0.03f}, f = {0.3f, -0.2f, 9.7f};
    qz_ahrs_update(&ahrs, g, f);
    t0 = now();
    for (int i = 0; i < N; i++) {
        g.x = 0.01f + 1e-5f * (float)i; /* keep the inputs moving so nothing is hoisted */
        qz_ahrs_update(&ahrs, g, f);
    }
    t1 = now();
    sink = ahrs.q_gyr.w;
    double ahrs_insn = per_count * (double)elapsed(t0, t1) / N;

    t0 = now();
    for (int i = 0; i < N; i++) {
        QzQuat q = qz_ahrs_quat(&ahrs);
        sink += q.w;
    }
    t1 = now();
    double quat_insn = per_count * (double)elapsed(t0, t1) / N;

    QzPaperAttitudeSettings ps = qz_paper_attitude_default_settings();
    QzPaperAttitude paper;
    qz_paper_attitude_init(&paper, &ps, (QzEuler){0.0f, 0.0f, 0.0f});
    t0 = now();
    for (int i = 0; i < N; i++) {
        g.x = 0.01f + 1e-5f * (float)i;
        qz_paper_attitude_update(&paper, g, 0.1f);
    }
    t1 = now();
    sink += paper.euler.phi;
    double paper_insn = per_count * (double)elapsed(t0, t1) / N;

    QzVehicleSettings vs = qz_vehicle_default_settings();
    QzVehicle v;
    qz_vehicle_init(&v, &vs);
    QzVehicleInputs in = {0u, {420u, 418u, 419u}, {512u, 511u, 202u}, true, 0.0f, QZ_FLIGHT_OPEN_LOOP, {0.0f, 0.0f, 0.0f}};
    QzVehicleOutputs out;
    qz_step(&v, &in, &out);
    in.throttle = 0.4f;
    t0 = now();
    for (int i = 1; i <= N; i++) {
        in.time_us = 100000u * (uint64_t)i;
        in.gyro_counts[0] = (uint16_t)(420 + (i & 3));
        qz_step(&v, &in, &out);
    }
    t1 = now();
    sink += out.esc.duty_pct[0];
    double tick_insn = per_count * (double)elapsed(t0, t1) / N;

    /* The controller (qz_control): STABILIZED's attitude loop and the rate PID at 1 kHz, then the
     * mixer, the thrust linearisation and the ESC pulses, with the attitude and rate moving. */
    QzControlSettings cs = qz_control_default_settings();
    QzControl ctl;
    qz_control_init(&ctl, &cs, 0.001f);
    QzMixerSettings mxs = qz_mixer_default_settings();
    QzMixer mixer;
    qz_mixer_init(&mixer, &mxs);
    QzEscSettings escs = qz_esc_default_settings();
    escs.protocol = QZ_ESC_ONESHOT125;
    QzQuat qa = qz_quat_from_rotvec((QzVec3){0.05f, -0.03f, 0.4f});
    QzVec3 w = {0.1f, -0.2f, 0.05f}, rate_sp = {0.0f, 0.0f, 0.0f};
    QzRateOutput ro;
    t0 = now();
    for (int i = 0; i < N; i++) {
        qa.x = 0.025f + 1e-6f * (float)i;
        rate_sp = qz_control_stabilized(&ctl, qa, 0.3f, -0.1f, 0.05f);
    }
    t1 = now();
    double stab_insn = per_count * (double)elapsed(t0, t1) / N;
    t0 = now();
    for (int i = 0; i < N; i++) {
        w.x = 0.1f + 1e-5f * (float)i;
        qz_control_rate(&ctl, rate_sp, w, 0u, &ro);
    }
    t1 = now();
    double rate_insn = per_count * (double)elapsed(t0, t1) / N;
    QzMixerOutput mo;
    QzEscOutput eo;
    float thr[QZ_MOTOR_COUNT];
    t0 = now();
    for (int i = 0; i < N; i++) {
        ro.torque_nm.x = 0.01f + 1e-6f * (float)i;
        qz_mixer_mix(&mixer, 3.9f, ro.torque_nm, &mo);
        qz_control_motor_throttle(&mo, cs.thrust_model_factor, thr);
        qz_esc_output_at(&escs, true, thr, 1000.0f, 8000000u, 0u, &eo);
    }
    t1 = now();
    double out_insn = per_count * (double)elapsed(t0, t1) / N;
    sink += eo.pulse_us[0] + ro.torque_nm.y;

    /* The node tick (link + vehicle), with nothing received and with one MANUAL_CONTROL per tick;
     * it sends its due telemetry either way (the default SR_* rates at 10 Hz ticks). */
    static QzNode node;
    static uint8_t tx[QZ_NODE_TX_MIN_CAPACITY];
    uint8_t frame[MAVLINK_MAX_PACKET_LEN];
    mavlink_status_t gcs = {0};
    mavlink_message_t mc;
    mavlink_msg_manual_control_pack_status(255, 190, &gcs, &mc, 1, 0, 0, 300, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0);
    uint16_t frame_len = mavlink_msg_to_send_buffer(frame, &mc);
    double node_insn[2];
    size_t tx_bytes = 0;
    for (int with_rx = 0; with_rx < 2; with_rx++) {
        qz_node_init(&node, NULL, 1);
        QzNodeInputs ni = {0u, {420u, 418u, 419u}, {512u, 511u, 202u}, 11.1f, 1.0f, NULL, 0u, tx, sizeof tx};
        QzNodeOutputs no;
        t0 = now();
        for (int i = 1; i <= N; i++) {
            ni.time_us = 100000u * (uint64_t)i;
            ni.gyro_counts[0] = (uint16_t)(420 + (i & 3));
            ni.rx = with_rx ? frame : NULL;
            ni.rx_len = with_rx ? frame_len : 0u;
            qz_node_step(&node, &ni, &no);
            tx_bytes += no.tx_len;
        }
        t1 = now();
        node_insn[with_rx] = per_count * (double)elapsed(t0, t1) / N;
    }
    sink += (float)tx_bytes;

    printf("instructions per call on Cortex-M4F (QEMU icount):\n");
    printf("  qz_ahrs_update            %7.0f\n", ahrs_insn);
    printf("  qz_ahrs_quat              %7.0f\n", quat_insn);
    printf("  qz_paper_attitude_update  %7.0f  (h = 0.1 s, one RK4 step)\n", paper_insn);
    printf("  qz_step (vehicle tick)    %7.0f  (Quetzal's estimator, open loop, mixer, ESC)\n", tick_insn);
    printf("  qz_node_step, no rx       %7.0f  (vehicle tick + link, telemetry at the SR_* rates)\n", node_insn[0]);
    printf("  qz_node_step, MANUAL_CTRL %7.0f  (one %u-byte frame parsed and handled per tick)\n", node_insn[1],
           (unsigned)frame_len);
    printf("  qz_control_update         %7.0f  (qz_control_stabilized %.0f + qz_control_rate %.0f)\n",
           stab_insn + rate_insn, stab_insn, rate_insn);
    printf("  mixer + thrust lin. + ESC %7.0f  (qz_mixer_mix, qz_control_motor_throttle, OneShot125)\n",
           out_insn);
    printf("state: QzAhrs %u bytes, QzVehicle %u bytes, QzNode %u bytes\n", (unsigned)sizeof(QzAhrs),
           (unsigned)sizeof(QzVehicle), (unsigned)sizeof(QzNode));
    return 0;
}
