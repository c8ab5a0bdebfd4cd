/*
 * UART0 of the mps2-an386: an ARM CMSDK APB UART (DDI0479C; QEMU hw/char/cmsdk-apb-uart.c), 8N1,
 * a one-byte holding register each way, no FIFO.
 *
 * RX: one byte of buffering is all the hardware has, so the RX interrupt drains it into a ring
 * the moment a byte lands; between ticks the core sleeps in WFI and a polled receiver would only
 * look once a tick (1 kB/s at 1 kHz, less than 50 Hz of MANUAL_CONTROL alone). When the ring is
 * full the ISR leaves the byte in the holding register and masks itself: QEMU then holds the rest
 * back in the socket (and a real sender overruns, counted by the hardware), until the main loop
 * has read the ring and unmasks it.
 *
 * TX: polled. The loop writes while TX-full is clear; QEMU sends each byte to the socket at once
 * (or drops it while no client is connected), so a tick's output normally leaves in one pass.
 */
#include "flight_board.h"

enum {
    UART0_BASE = 0x40004000u,
    REG_DATA = 0x00u,
    REG_STATE = 0x04u,
    REG_CTRL = 0x08u,
    REG_INTSTATUS = 0x0Cu,
    REG_BAUDDIV = 0x10u,
    STATE_TXFULL = 1u << 0,
    STATE_RXFULL = 1u << 1,
    STATE_RXOVERRUN = 1u << 3,
    CTRL_TX_EN = 1u << 0,
    CTRL_RX_EN = 1u << 1,
    CTRL_RX_INTEN = 1u << 3,
    INT_RX = 1u << 1,
    /* Below 16 the part (and QEMU) refuses to transmit at all. */
    BAUDDIV_MIN = 16u,
};

/* Powers of two, so the free-running indices wrap with a mask. RX holds a couple of bursts of
 * parameter traffic; TX holds several ticks of the node's output (512 bytes at most each). */
#define RX_SIZE 2048u
#define TX_SIZE 4096u

static inline volatile uint32_t *reg(uint32_t offset)
{
    return (volatile uint32_t *)(UART0_BASE + offset);
}

/* Single producer, single consumer: the ISR writes rx_head, the loop rx_tail; each index is one
 * aligned word, so reading the other side's needs no lock. */
static uint8_t rx_ring[RX_SIZE];
static volatile uint32_t rx_head, rx_tail;
static uint8_t tx_ring[TX_SIZE];
static uint32_t tx_head, tx_tail; /* the loop alone touches TX */
static uint32_t tx_dropped;

void flight_uart_init(uint32_t baud)
{
    uint32_t div = baud > 0u ? (uint32_t)FLIGHT_SYSCLK_HZ / baud : BAUDDIV_MIN;
    *reg(REG_CTRL) = 0u;
    *reg(REG_BAUDDIV) = div < BAUDDIV_MIN ? BAUDDIV_MIN : div;
    *reg(REG_STATE) = STATE_RXOVERRUN; /* write-one-to-clear */
    rx_head = rx_tail = 0u;
    tx_head = tx_tail = 0u;
    *reg(REG_CTRL) = CTRL_TX_EN | CTRL_RX_EN | CTRL_RX_INTEN;
}

void flight_uart_rx_isr(void)
{
    for (;;) {
        /* Clear the interrupt before looking at RX-full: a byte landing after the look raises it
         * again, so none is left waiting with the interrupt low. */
        *reg(REG_INTSTATUS) = INT_RX;
        if ((*reg(REG_STATE) & STATE_RXFULL) == 0u) {
            return;
        }
        uint32_t head = rx_head;
        if (head - rx_tail >= RX_SIZE) {
            *reg(REG_CTRL) = CTRL_TX_EN | CTRL_RX_EN; /* full: back-pressure, see above */
            return;
        }
        rx_ring[head & (RX_SIZE - 1u)] = (uint8_t)*reg(REG_DATA);
        __asm__ __volatile__("dmb" ::: "memory"); /* the byte before the index that publishes it */
        rx_head = head + 1u;
    }
}

size_t flight_uart_read(uint8_t *dst, size_t cap)
{
    uint32_t tail = rx_tail;
    const uint32_t head = rx_head;
    __asm__ __volatile__("dmb" ::: "memory");
    size_t n = 0;
    while (tail != head && n < cap) {
        dst[n++] = rx_ring[tail & (RX_SIZE - 1u)];
        tail++;
    }
    rx_tail = tail;
    if ((*reg(REG_CTRL) & CTRL_RX_INTEN) == 0u) {
        /* Room again: unmask; a byte left waiting in the register interrupts at once. */
        *reg(REG_CTRL) = CTRL_TX_EN | CTRL_RX_EN | CTRL_RX_INTEN;
    }
    return n;
}

bool flight_uart_write(const uint8_t *src, size_t n)
{
    if (n > TX_SIZE - (tx_head - tx_tail)) {
        tx_dropped++;
        return false;
    }
    for (size_t i = 0; i < n; i++) {
        tx_ring[(tx_head + (uint32_t)i) & (TX_SIZE - 1u)] = src[i];
    }
    tx_head += (uint32_t)n;
    return true;
}

void flight_uart_service(void)
{
    while (tx_tail != tx_head && (*reg(REG_STATE) & STATE_TXFULL) == 0u) {
        *reg(REG_DATA) = tx_ring[tx_tail & (TX_SIZE - 1u)];
        tx_tail++;
    }
}

uint32_t flight_uart_tx_dropped(void) { return tx_dropped; }
