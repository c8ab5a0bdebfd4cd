/*
 * HIL mode's lockstep link on UART1: the host's simulator sends one sensor frame per tick, the
 * board runs one node tick on it and answers with one actuator frame. Time is the host's: the
 * board never reads a clock, so however fast or slow the host steps, the node sees the same run.
 *
 * Every frame, little-endian:  A5 5A  type  payload  crc16
 *   crc16: CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, not reflected) over type and payload.
 *   type 0x01 sensor (host -> board), 36 bytes: tick u32, time_us u64, gyro counts 3 x u16,
 *        acc counts 3 x u16, battery V f32, battery A f32 (NaN: none), UART0 bytes sent u32
 *   type 0x02 actuator (board -> host), 26 bytes: tick u32, ESC pulse widths 4 x f32 (us),
 *        armed u8, flight mode u8, frames dropped u32
 *   type 0x03 NAK (board -> host), 8 bytes: the tick expected next u32, frames dropped u32
 * A sensor frame with a bad CRC, an unknown type or a tick other than the one expected is
 * dropped (never acted on), counted and NAKed, so the host resends at once instead of waiting.
 */
#include <string.h>

#include "flight_board.h"

enum {
    SYNC0 = 0xA5,
    SYNC1 = 0x5A,
    TYPE_SENSOR = 0x01,
    TYPE_ACTUATOR = 0x02,
    TYPE_NAK = 0x03,
    SENSOR_PAYLOAD = 36,
    ACTUATOR_PAYLOAD = 26,
    NAK_PAYLOAD = 8,
    HEAD = 3, /* sync, sync, type */
    CRC_LEN = 2,
    SENSOR_FRAME = HEAD + SENSOR_PAYLOAD + CRC_LEN,
    /* QEMU passes bytes on at socket speed whatever the divisor; a real link wants a fast rate
     * (1 kHz of 41 + 31 bytes is about 720 kbit/s of 8N1 with both ways' frames). */
    HIL_BAUD = 1000000,
};

static uint8_t frame[SENSOR_FRAME];
static size_t have;          /* bytes of the frame being received */
static uint32_t expected;    /* the tick the next sensor frame must carry */
static uint32_t dropped;

static uint16_t crc16(const uint8_t *p, size_t n)
{
    uint16_t crc = 0xFFFFu;
    for (size_t i = 0; i < n; i++) {
        crc ^= (uint16_t)(p[i] << 8);
        for (int b = 0; b < 8; b++) {
            crc = (crc & 0x8000u) != 0u ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
        }
    }
    return crc;
}

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static float get_f32(const uint8_t *p)
{
    const uint32_t u = get_u32(p);
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

static uint8_t *put_u32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++) {
        *p++ = (uint8_t)(v >> (8 * i));
    }
    return p;
}

static uint8_t *put_f32(uint8_t *p, float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    return put_u32(p, u);
}

/* Frames the payload at out[HEAD..] and sends it; n is the payload length. */
static void send(uint8_t *out, uint8_t type, size_t n)
{
    out[0] = SYNC0;
    out[1] = SYNC1;
    out[2] = type;
    const uint16_t crc = crc16(out + 2, n + 1u);
    out[HEAD + n] = (uint8_t)crc;
    out[HEAD + n + 1u] = (uint8_t)(crc >> 8);
    (void)flight_uart_write(FLIGHT_UART_HIL, out, HEAD + n + CRC_LEN);
    flight_uart_service();
}

static void drop(void)
{
    uint8_t out[HEAD + NAK_PAYLOAD + CRC_LEN];
    dropped++;
    uint8_t *p = put_u32(out + HEAD, expected);
    (void)put_u32(p, dropped);
    send(out, TYPE_NAK, NAK_PAYLOAD);
}

void flight_hil_start(void)
{
    have = 0;
    expected = 0;
    dropped = 0;
    flight_uart_init(FLIGHT_UART_HIL, HIL_BAUD);
}

/* Feeds one byte to the receiver; true when it completes a good, in-sequence sensor frame. */
static bool receive(uint8_t b)
{
    if ((have == 0u && b != SYNC0) || (have == 1u && b != SYNC1)) {
        have = b == SYNC0 ? 1u : 0u; /* hunting for the sync word: garbage is skipped, not counted */
        return false;
    }
    frame[have++] = b;
    if (have == HEAD && b != TYPE_SENSOR) {
        have = 0;
        drop();
        return false;
    }
    if (have < SENSOR_FRAME) {
        return false;
    }
    have = 0;
    const uint16_t crc = (uint16_t)(frame[SENSOR_FRAME - 2] | frame[SENSOR_FRAME - 1] << 8);
    if (crc != crc16(frame + 2, SENSOR_FRAME - 2u - CRC_LEN) || get_u32(frame + HEAD) != expected) {
        drop();
        return false;
    }
    return true;
}

void flight_hil_wait(FlightHilSensors *s)
{
    for (;;) {
        uint8_t b;
        while (flight_uart_read(FLIGHT_UART_HIL, &b, 1) == 1u) {
            if (!receive(b)) {
                continue;
            }
            const uint8_t *p = frame + HEAD;
            s->tick = get_u32(p);
            s->time_us = (uint64_t)get_u32(p + 4) | (uint64_t)get_u32(p + 8) << 32;
            for (int i = 0; i < 3; i++) {
                s->gyro_counts[i] = (uint16_t)(p[12 + 2 * i] | p[13 + 2 * i] << 8);
                s->acc_counts[i] = (uint16_t)(p[18 + 2 * i] | p[19 + 2 * i] << 8);
            }
            s->battery_v = get_f32(p + 24);
            s->battery_a = get_f32(p + 28);
            s->gcs_bytes = get_u32(p + 32);
            expected++;
            return;
        }
        /* Masked between the look and WFI, so a byte landing in between still wakes it. */
        __asm__ __volatile__("cpsid i" ::: "memory");
        if (!flight_uart_pending(FLIGHT_UART_HIL)) {
            __asm__ __volatile__("wfi" ::: "memory");
        }
        __asm__ __volatile__("cpsie i" ::: "memory");
        flight_uart_service();
    }
}

void flight_hil_reply(uint32_t tick, const float pulse_us[4], bool armed, uint8_t mode)
{
    uint8_t out[HEAD + ACTUATOR_PAYLOAD + CRC_LEN];
    uint8_t *p = put_u32(out + HEAD, tick);
    for (int i = 0; i < 4; i++) {
        p = put_f32(p, pulse_us[i]);
    }
    *p++ = armed ? 1u : 0u;
    *p++ = mode;
    (void)put_u32(p, dropped);
    send(out, TYPE_ACTUATOR, ACTUATOR_PAYLOAD);
}

uint32_t flight_hil_dropped(void) { return dropped; }
