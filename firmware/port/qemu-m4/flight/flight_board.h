/*
 * The board layer of the flight image on QEMU's mps2-an386 (Cortex-M4F, AN386 FPGA image): what
 * flight_main.c needs from the hardware, and what a real board port replaces file by file.
 *
 *   uart_cmsdk.c        UART0 (CMSDK APB UART at 0x40004000): the MAVLink link; UART1
 *                       (0x40005000): the HIL lockstep link, in HIL mode only
 *   hil_uart1.c         HIL mode: the sensor and actuator frames on UART1 (firmware/port/qemu-m4/README.md)
 *   tick_systick.c      SysTick: one interrupt per IMU period, the tick's time in microseconds
 *   vectors.c           the vector table this image installs (VTOR) and the NVIC set-up
 *   param_semihost.c    the parameter store: a file on the host through semihosting
 *
 * Globals live here and only here (the core has none): the ring buffers, the tick counter.
 */
#ifndef FLIGHT_BOARD_H
#define FLIGHT_BOARD_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "quetzal/qz_params.h"

/* The MPS2's SYSCLK, which clocks the core (and so SysTick with CLKSOURCE = processor) and the
 * APB peripherals, the UARTs among them (QEMU hw/arm/mps2.c: SYSCLK_FRQ). */
enum { FLIGHT_SYSCLK_HZ = 25000000, FLIGHT_CYCLES_PER_US = FLIGHT_SYSCLK_HZ / 1000000 };

/* ---------------------------------------------------------------- UART0, UART1 */

typedef enum {
    FLIGHT_UART_GCS = 0, /* UART0: MAVLink (QEMU's first -serial) */
    FLIGHT_UART_HIL = 1, /* UART1: the HIL frames (the second -serial) */
} FlightUartPort;

/* 8N1 at baud; polled TX, RX drained by the RX interrupt into a ring. QEMU forwards bytes as fast
 * as the socket takes them whatever the rate; on a real board the rate is the radio's. */
void flight_uart_init(FlightUartPort port, uint32_t baud);
/* Moves up to cap received bytes into dst; returns how many. */
size_t flight_uart_read(FlightUartPort port, uint8_t *dst, size_t cap);
/* Bytes are waiting in the RX ring (call with interrupts masked before a WFI). */
bool flight_uart_pending(FlightUartPort port);
/* Queues n bytes whole, or none of them (false) when the TX ring has no room: a tick's output is
 * a run of whole MAVLink frames, and half a frame is worse than a lost one. */
bool flight_uart_write(FlightUartPort port, const uint8_t *src, size_t n);
/* Hands queued bytes of every open UART to its transmitter while it has room; call every pass. */
void flight_uart_service(void);
/* Writes whose bytes did not fit the TX ring (the other end not reading). */
uint32_t flight_uart_tx_dropped(FlightUartPort port);
void flight_uart0_rx_isr(void);
void flight_uart1_rx_isr(void);

/* ---------------------------------------------------------------- the tick */

/* Starts SysTick with one interrupt every period_cycles of FLIGHT_SYSCLK_HZ (2 .. 2^24), the IMU
 * sample period. The tick times count on from the last one taken, so a new period (IMU_RATE
 * changed over the link) keeps them increasing. */
void flight_tick_start(uint32_t period_cycles);
/* Sleeps (WFI) until a tick is due, servicing the UART at every wake-up; returns the tick's time
 * in microseconds since boot. A loop more than max_late ticks behind skips to the latest one, as a
 * board whose sensor overwrote the samples nobody read; *skipped counts the ticks lost. */
uint64_t flight_tick_wait(uint32_t max_late, uint32_t *skipped);
void flight_systick_isr(void);

/* ---------------------------------------------------------------- interrupts */

/* Points VTOR at this image's vector table and enables the UART0 RX interrupt, and with hil
 * UART1's too. */
void flight_vectors_install(bool hil);

/* ---------------------------------------------------------------- HIL mode (hil_uart1.c) */

/* One sensor frame: what the simulator's IMU read for tick `tick` at time_us, and the count of
 * bytes the host had sent on UART0 before it (those bytes belong to this tick). */
typedef struct {
    uint32_t tick;
    uint64_t time_us;
    uint16_t gyro_counts[3], acc_counts[3];
    float battery_v, battery_a;
    uint32_t gcs_bytes;
} FlightHilSensors;

/* Opens UART1 for the frames; the first sensor frame expected is tick 0. */
void flight_hil_start(void);
/* Sleeps (WFI) until the next good sensor frame in sequence; a corrupt or out-of-sequence frame
 * is dropped, counted and answered with a NAK. */
void flight_hil_wait(FlightHilSensors *s);
/* The actuator frame answering tick: the ESC pulses the board would send, armed, flight mode. */
void flight_hil_reply(uint32_t tick, const float pulse_us[4], bool armed, uint8_t mode);
/* Frames dropped so far. */
uint32_t flight_hil_dropped(void);

/* ---------------------------------------------------------------- the parameter store */

/* Room for the by-name image of the largest table (qz_params.h). */
enum {
    FLIGHT_PARAM_IMAGE_MAX = QZ_PARAMS_IMAGE_HEADER + QZ_PARAMS_MAX * QZ_PARAMS_IMAGE_RECORD +
                             QZ_PARAMS_IMAGE_CRC,
    FLIGHT_PATH_MAX = 200
};

typedef struct {
    char path[FLIGHT_PATH_MAX];       /* the file on the host, relative to QEMU's working directory */
    char tmp_path[FLIGHT_PATH_MAX + 4];
    uint8_t image[FLIGHT_PARAM_IMAGE_MAX];
    int loaded;                       /* what load returned: values, 0 (no file), -1 (unreadable) */
    uint32_t saves, save_failures;
} FlightParamFile;

/* A store on the host file path (NULL or "": no store). The QzParamStore points into *file. */
QzParamStore flight_param_store(FlightParamFile *file, const char *path);
/* Writes a NUL-terminated text to the host's stdout (semihosting SYS_WRITE0). */
void flight_semihost_print(const char *text);
/* Word `index` of the semihosting command line (0 is the program name) into buf; false when
 * there is none. */
bool flight_semihost_arg(unsigned index, char *buf, size_t cap);

#endif
