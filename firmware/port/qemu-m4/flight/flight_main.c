/*
 * The whole flight firmware on the emulated board: a QzNode ticked at the vehicle's IMU_RATE,
 * talking MAVLink 2 over UART0, its parameters kept in a host file. What a board's main() does,
 * with the sensors and the motors the board does not have stood in for:
 *
 *   SysTick ──► wait for the tick ──► UART bytes in ──► sensors (a vehicle at rest on the bench)
 *                                                          │
 *   UART bytes out ◄── node output ◄── qz_node_step ◄──────┘     (ESC pulses: SERVO_OUTPUT_RAW)
 *
 * Usage (run-flight.sh): the semihosting command line's first argument names the parameter file;
 * without one it is FLIGHT_DEFAULT_PARAMS in QEMU's working directory. A missing file: defaults.
 * A second argument `hil` selects hardware-in-the-loop mode (hil_uart1.c): no SysTick and no bench
 * sensors; each sensor frame from the host's simulator on UART1 is one tick, at the frame's time,
 * answered with the tick's ESC pulses, MAVLink staying on UART0.
 */
#include <math.h>
#include <string.h>

#include "quetzal/qz.h"
#include "flight_board.h"

#define FLIGHT_DEFAULT_PARAMS "qz_flight_params.bin"

enum {
    SYSTEM_ID = 1,
    UART_BAUD = 115200,
    /* A tick run this late is stale: skip to the newest rather than replay a backlog (QEMU
     * descheduled on a busy host, or a stop in the debugger). */
    MAX_LATE_TICKS = 20,
    RX_CHUNK = 1024, /* bytes handed to one tick; the rest waits in the ring for the next */
};

static const float STANDARD_GRAVITY = 9.80665f;
/* A 3S pack resting at about 3.9 V a cell: above the arming and failsafe limits. */
static const float BENCH_BATTERY_V = 11.7f;

/* The vehicle on the bench: the ADC counts its default sensors give at rest and level, with a
 * pseudo-random dither so that the counts move as a real converter's do (a reading stuck on one
 * count looks like a dead sensor). */
typedef struct {
    float gyro_counts[3], acc_counts[3]; /* exact, fractional counts */
    uint32_t rng;                        /* xorshift32 state, seeded: every run the same */
} BenchSensors;

/* The count a default analog chain (qz_gyro.h) reads for a sensor reading in its own unit;
 * the sensors are ideal, so the default identity calibration reads them right. */
static float chain_counts(const QzGyroSettings *s, int axis, float reading)
{
    const float volts = s->zero_rate_v[axis] + s->sensitivity_v_per_unit[axis] * reading;
    return volts / s->adc_vref_v * (float)s->adc_full_scale;
}

static void bench_init(BenchSensors *b)
{
    const QzGyroSettings gyro = qz_gyro_default_settings();
    const QzGyroSettings acc = qz_acc_default_settings();
    /* Level and still: no rate; the specific force of a body at rest is -g on FRD z (up). */
    const float force[3] = {0.0f, 0.0f, -STANDARD_GRAVITY};
    for (int i = 0; i < 3; i++) {
        b->gyro_counts[i] = chain_counts(&gyro, i, 0.0f);
        b->acc_counts[i] = chain_counts(&acc, i, force[i]);
    }
    b->rng = 0x2545F491u;
}

static float bench_uniform(BenchSensors *b)
{
    uint32_t x = b->rng;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    b->rng = x;
    return (float)(x >> 8) * (1.0f / 16777216.0f); /* [0, 1) */
}

/* Triangular dither of +-1 count: the rounded counts average to the exact value. */
static uint16_t bench_count(BenchSensors *b, float exact)
{
    const float t = bench_uniform(b) + bench_uniform(b) - 1.0f;
    const float c = floorf(exact + t + 0.5f);
    return (uint16_t)(c < 0.0f ? 0.0f : c > 65535.0f ? 65535.0f : c);
}

static void bench_sample(BenchSensors *b, QzNodeInputs *in)
{
    for (int i = 0; i < 3; i++) {
        in->gyro_counts[i] = bench_count(b, b->gyro_counts[i]);
        in->acc_counts[i] = bench_count(b, b->acc_counts[i]);
    }
    in->battery_v = BENCH_BATTERY_V;
    in->battery_a = NAN; /* no current sensor on this board */
}

/* SysTick cycles per IMU sample at the node's IMU_RATE. */
static uint32_t period_cycles(const QzNode *node)
{
    const float rate_hz = node->vehicle.settings.imu_rate_hz;
    return (uint32_t)((float)FLIGHT_SYSCLK_HZ / rate_hz + 0.5f);
}

/* Appends s at p; returns the end (the NUL is written, not counted). */
static char *put_str(char *p, const char *s)
{
    while (*s != '\0') {
        *p++ = *s++;
    }
    *p = '\0';
    return p;
}

/* Appends the decimal digits of v at p; returns the end. */
static char *put_u32(char *p, uint32_t v)
{
    char digits[10];
    int n = 0;
    do {
        digits[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v != 0u);
    while (n > 0) {
        *p++ = digits[--n];
    }
    return p;
}

/* One line on the host's stdout (semihosting, not printf: newlib's stdio would bring its heap). */
static void boot_line(const char *path, float rate_hz, int loaded, bool hil)
{
    char line[FLIGHT_PATH_MAX + 160];
    char *p = line;
    p = put_str(p, "qz_flight_qemu: system ");
    p = put_u32(p, SYSTEM_ID);
    p = put_str(p, ", IMU_RATE ");
    p = put_u32(p, (uint32_t)(rate_hz + 0.5f));
    p = put_str(p, hil ? " Hz, MAVLink 2 on UART0, HIL lockstep on UART1; parameters "
                       : " Hz, MAVLink 2 on UART0; parameters ");
    p = put_str(p, path);
    p = put_str(p, loaded > 0 ? ": loaded\n" : loaded < 0 ? ": unreadable, defaults in use\n"
                                                        : ": no file yet, defaults\n");
    flight_semihost_print(line);
}

/* The port's instances: statics, not locals, so their size shows in the map file. */
static QzNode node;
static FlightParamFile param_file;
static BenchSensors bench;
static uint8_t rx_buf[RX_CHUNK];
static uint8_t tx_buf[QZ_NODE_TX_MIN_CAPACITY];
static uint32_t gcs_taken; /* HIL: UART0 bytes handed to ticks so far (wraps with the host's count) */

/* HIL: the UART0 bytes the host sent before this tick's frame, which it counts for us: waiting for
 * them makes each tick's ground input the same however the two sockets' bytes interleave. A tick
 * takes at most RX_CHUNK; the rest goes to the next. */
static size_t gcs_bytes_for(uint32_t sent)
{
    size_t n = 0;
    for (;;) {
        const size_t got = flight_uart_read(FLIGHT_UART_GCS, rx_buf + n, sizeof rx_buf - n);
        n += got;
        gcs_taken += (uint32_t)got;
        if ((int32_t)(sent - gcs_taken) <= 0 || n == sizeof rx_buf) {
            return n;
        }
        __asm__ __volatile__("cpsid i" ::: "memory");
        if (!flight_uart_pending(FLIGHT_UART_GCS)) {
            __asm__ __volatile__("wfi" ::: "memory");
        }
        __asm__ __volatile__("cpsie i" ::: "memory");
    }
}

/* HIL mode: one tick per sensor frame, for ever. */
static void hil_loop(void)
{
    flight_hil_start();
    for (;;) {
        FlightHilSensors s;
        flight_hil_wait(&s);
        QzNodeInputs in;
        in.time_us = s.time_us;
        memcpy(in.gyro_counts, s.gyro_counts, sizeof in.gyro_counts);
        memcpy(in.acc_counts, s.acc_counts, sizeof in.acc_counts);
        in.battery_v = s.battery_v;
        in.battery_a = s.battery_a;
        in.rx = rx_buf;
        in.rx_len = gcs_bytes_for(s.gcs_bytes);
        in.tx = tx_buf;
        in.tx_capacity = sizeof tx_buf;

        QzNodeOutputs out;
        (void)qz_node_step(&node, &in, &out); /* a refused tick is reported over the link */
        (void)flight_uart_write(FLIGHT_UART_GCS, tx_buf, out.tx_len);
        flight_hil_reply(s.tick, out.vehicle.esc.pulse_us, out.vehicle.armed, out.vehicle.control.mode);
        flight_uart_service();
    }
}

int main(void)
{
    char path[FLIGHT_PATH_MAX];
    if (!flight_semihost_arg(1, path, sizeof path)) {
        strcpy(path, FLIGHT_DEFAULT_PARAMS);
    }
    char mode[8];
    const bool hil = flight_semihost_arg(2, mode, sizeof mode) && strcmp(mode, "hil") == 0;
    QzParamStore store = flight_param_store(&param_file, path);
    if (qz_node_init(&node, &store, SYSTEM_ID) != QZ_OK) {
        flight_semihost_print("qz_flight_qemu: the firmware refused its parameters (qz_node_init)\n");
        return 1;
    }
    uint32_t period = period_cycles(&node);
    boot_line(path, node.vehicle.settings.imu_rate_hz, param_file.loaded, hil);

    flight_uart_init(FLIGHT_UART_GCS, UART_BAUD);
    if (hil) {
        flight_vectors_install(true);
        hil_loop();
    }
    bench_init(&bench);
    flight_vectors_install(false);
    flight_tick_start(period);

    uint32_t skipped = 0; /* ticks lost to a late loop (for the debugger: nothing reports it) */
    for (;;) {
        QzNodeInputs in;
        in.time_us = flight_tick_wait(MAX_LATE_TICKS, &skipped);
        bench_sample(&bench, &in);
        in.rx = rx_buf;
        in.rx_len = flight_uart_read(FLIGHT_UART_GCS, rx_buf, sizeof rx_buf);
        in.tx = tx_buf;
        in.tx_capacity = sizeof tx_buf;

        QzNodeOutputs out;
        (void)qz_node_step(&node, &in, &out); /* a refused tick is reported over the link */
        /* out.vehicle.esc would drive the board's PWM timer here; this board has none, and the
         * node reports the pulses in SERVO_OUTPUT_RAW. */
        (void)flight_uart_write(FLIGHT_UART_GCS, tx_buf, out.tx_len);
        flight_uart_service();

        if (out.params_changed && period_cycles(&node) != period) {
            period = period_cycles(&node); /* IMU_RATE set over the link: retime the tick */
            flight_tick_start(period);
        }
    }
}
