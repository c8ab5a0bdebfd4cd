/*
 * Instructions per call of the core's hot functions on the emulated Cortex-M4F, and the cost of the
 * whole firmware tick as a board runs it (issue 7: <= 4,000 instructions per tick).
 *
 * QEMU does not model the cycle counter, but with `-icount shift=0` its virtual clock advances
 * exactly 1 ns per instruction, and SysTick (clocked from the 25 MHz MPS2 system clock) counts
 * virtual time: one SysTick count is 40 instructions. A loop of a known instruction count
 * calibrates the factor, so the printed figures are instructions, not guesses.
 * Run: run-qemu.sh --icount build/arm/bench_m4.
 *
 * With -DQZ_BENCH_HOST the same file builds on the host (the clock reads 0, so the figures are
 * meaningless), for `valgrind --tool=callgrind`, which splits the same ticks by function.
 */
#include <stdint.h>
#include <stdio.h>

#include "quetzal/qz.h"
#include "bench_m4.h"

#ifdef QZ_BENCH_HOST
uint32_t bench_now(void) { return 0u; }
static void start_systick(void) {}
#else
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

uint32_t bench_now(void) { return SYST_CVR; } /* counts down */

static void start_systick(void)
{
    SYST_RVR = 0x00FFFFFFu;
    SYST_CVR = 0u;
    SYST_CSR = 5u; /* enable, processor clock, no interrupt */
}
#endif


uint32_t bench_elapsed(uint32_t t0, uint32_t t1) { return (t0 - t1) & 0x00FFFFFFu; }

/* A loop of exactly 4 instructions per iteration (subs, nop, nop, bne) after the setup. */
static void known_loop(uint32_t n)
{
#ifdef QZ_BENCH_HOST
    (void)n;
#else
    __asm volatile("1: subs %0, %0, #1\n nop\n nop\n bne 1b\n" : "+r"(n) : : "cc");
#endif
}

volatile float bench_sink;
double bench_per_count;

double bench_insn(uint32_t t0, uint32_t t1, int calls)
{
    return bench_per_count * (double)bench_elapsed(t0, t1) / calls;
}

/* qz_ahrs_update at 1 kHz with one tune, leaving the estimator in *ahrs. */
static double bench_ahrs_update(QzAhrs *ahrs, QzAhrsSettings as)
{
    qz_ahrs_init(ahrs, &as, 0.001f);
    QzVec3 g = {0.01f, -0.02f, 0.03f}, f = {0.3f, -0.2f, 9.7f};
    qz_ahrs_update(ahrs, g, f);
    uint32_t t0 = bench_now();
    for (int i = 0; i < N; i++) {
        g.x = 0.01f + 1e-5f * (float)i; /* keep the inputs moving so nothing is hoisted */
        qz_ahrs_update(ahrs, g, f);
    }
    uint32_t t1 = bench_now();
    bench_sink += ahrs->q_gyr.w;
    return bench_insn(t0, t1, N);
}

/* The core's parts one at a time, at the rates their own docs quote. */
static void bench_parts(void)
{
    QzAhrs ahrs;
    double ahrs_insn = bench_ahrs_update(&ahrs, qz_ahrs_default_settings());
    double flight_insn = bench_ahrs_update(&ahrs, qz_ahrs_flight_settings()); /* the vehicle's */
    QzVec3 g = {0.01f, -0.02f, 0.03f};

    uint32_t t0 = bench_now();
    for (int i = 0; i < N; i++) {
        QzQuat q = qz_ahrs_quat(&ahrs);
        bench_sink += q.w;
    }
    uint32_t t1 = bench_now();
    double quat_insn = bench_insn(t0, t1, N);

    QzPaperAttitudeSettings ps = qz_paper_attitude_default_settings();
    QzPaperAttitude paper;
    qz_paper_attitude_init(&paper, &ps, (QzEuler){0.0f, 0.0f, 0.0f});
    t0 = bench_now();
    for (int i = 0; i < N; i++) {
        g.x = 0.01f + 1e-5f * (float)i;
        qz_paper_attitude_update(&paper, g, 0.1f);
    }
    t1 = bench_now();
    bench_sink += paper.euler.phi;
    double paper_insn = bench_insn(t0, t1, N);

    QzVehicleSettings vs = qz_vehicle_default_settings();
    static QzVehicle v;
    qz_vehicle_init(&v, &vs);
    QzVehicleInputs in = {.time_us = 0u, .gyro_counts = {420u, 418u, 419u}, .acc_counts = {512u, 511u, 202u},
                          .arm = true, .throttle = 0.0f, .mode = QZ_FLIGHT_OPEN_LOOP};
    QzVehicleOutputs out;
    qz_step(&v, &in, &out);
    in.throttle = 0.4f;
    t0 = bench_now();
    for (int i = 1; i <= N; i++) {
        in.time_us = 100000u * (uint64_t)i;
        in.gyro_counts[0] = (uint16_t)(420 + (i & 3));
        qz_step(&v, &in, &out);
    }
    t1 = bench_now();
    bench_sink += out.esc.duty_pct[0];
    double tick_insn = bench_insn(t0, t1, N);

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
    t0 = bench_now();
    for (int i = 0; i < N; i++) {
        qa.x = 0.025f + 1e-6f * (float)i;
        rate_sp = qz_control_stabilized(&ctl, qa, 0.3f, -0.1f, 0.05f);
    }
    t1 = bench_now();
    double stab_insn = bench_insn(t0, t1, N);
    t0 = bench_now();
    for (int i = 0; i < N; i++) {
        w.x = 0.1f + 1e-5f * (float)i;
        qz_control_rate(&ctl, rate_sp, w, 0u, &ro);
    }
    t1 = bench_now();
    double rate_insn = bench_insn(t0, t1, N);
    QzMixerOutput mo;
    QzEscOutput eo;
    float thr[QZ_MOTOR_COUNT];
    t0 = bench_now();
    for (int i = 0; i < N; i++) {
        ro.torque_nm.x = 0.01f + 1e-6f * (float)i;
        qz_mixer_mix(&mixer, 3.9f, ro.torque_nm, &mo);
        qz_control_motor_throttle(&mo, cs.thrust_model_factor, thr);
        qz_esc_output_at(&escs, true, thr, 1000.0f, 8000000u, 0u, &eo);
    }
    t1 = bench_now();
    double out_insn = bench_insn(t0, t1, N);
    bench_sink += eo.pulse_us[0] + ro.torque_nm.y;

    printf("instructions per call on Cortex-M4F (QEMU icount):\n");
    printf("  qz_ahrs_update            %7.0f  (general tune, qz_ahrs_default_settings)\n", ahrs_insn);
    printf("  qz_ahrs_update            %7.0f  (flight tune, qz_ahrs_flight_settings: the vehicle's)\n",
           flight_insn);
    printf("  qz_ahrs_quat              %7.0f\n", quat_insn);
    printf("  qz_paper_attitude_update  %7.0f  (h = 0.1 s, one RK4 step)\n", paper_insn);
    printf("  qz_step (vehicle tick)    %7.0f  (Quetzal's estimator, open loop, mixer, ESC; 10 Hz)\n", tick_insn);
    printf("  qz_control_update         %7.0f  (qz_control_stabilized %.0f + qz_control_rate %.0f)\n",
           stab_insn + rate_insn, stab_insn, rate_insn);
    printf("  mixer + thrust lin. + ESC %7.0f  (qz_mixer_mix, qz_control_motor_throttle, OneShot125)\n",
           out_insn);
}

int main(void)
{
    start_systick();
    uint32_t t0 = bench_now();
    known_loop(100000u);
    uint32_t t1 = bench_now();
    bench_per_count = 400000.0 / (double)bench_elapsed(t0, t1);
#ifdef QZ_BENCH_HOST
    bench_per_count = 0.0;
#endif
    printf("calibration: %.2f instructions per SysTick count (expect 40 with -icount shift=0)\n", bench_per_count);
    bench_parts();
    int status = bench_flight();
    printf("state: QzAhrs %u bytes, QzVehicle %u bytes, QzNode %u bytes\n", (unsigned)sizeof(QzAhrs),
           (unsigned)sizeof(QzVehicle), (unsigned)sizeof(QzNode));
    return status;
}
