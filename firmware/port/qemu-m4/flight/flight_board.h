/*
 * The board layer of the flight image on QEMU's mps2-an386 (Cortex-M4F, AN386 FPGA image): what
 * flight_main.c needs from the hardware, and what a real board port replaces file by file.
 *
 *   uart_cmsdk.c        UART0 (CMSDK APB UART at 0x40004000): the MAVLink link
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

/* ---------------------------------------------------------------- UART0 */

/* 8N1 at baud; polled TX, RX drained by the RX interrupt into a ring. QEMU forwards bytes as fast
 * as the socket takes them whatever the rate; on a real board the rate is the radio's. */
void flight_uart_init(uint32_t baud);
/* Moves up to cap received bytes into dst; returns how many. */
size_t flight_uart_read(uint8_t *dst, size_t cap);
/* Queues n bytes whole, or none of them (false) when the TX ring has no room: a tick's output is
 * a run of whole MAVLink frames, and half a frame is worse than a lost one. */
bool flight_uart_write(const uint8_t *src, size_t n);
/* Hands queued bytes to the transmitter while it has room; call every loop pass. */
void flight_uart_service(void);
/* Ticks whose output did not fit the TX ring (the ground not reading). */
uint32_t flight_uart_tx_dropped(void);
void flight_uart_rx_isr(void);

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

/* Points VTOR at this image's vector table and enables the UART0 RX interrupt. */
void flight_vectors_install(void);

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
/* The semihosting command line's second word (the first is the program name) into buf; false when
 * there is none. */
bool flight_semihost_arg1(char *buf, size_t cap);

#endif
