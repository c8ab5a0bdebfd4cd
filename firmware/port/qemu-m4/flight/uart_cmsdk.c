/*
 * UART0 and UART1 of the mps2-an386: ARM CMSDK APB UARTs (DDI0479C; QEMU hw/char/cmsdk-apb-uart.c),
 * 8N1, a one-byte holding register each way, no FIFO. UART0 carries MAVLink; UART1 the HIL
 * lockstep frames (hil_uart1.c), and is only opened in HIL mode.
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
 * parameter traffic; TX holds several ticks of the node's output (512 bytes at most each). The
 * HIL port's frames are tens of bytes, one each way per tick. */
#define RX_SIZE 2048u
#define TX_SIZE 4096u

typedef struct {
    /* Single producer, single consumer: the ISR writes rx_head, the loop rx_tail; each index is
     * one aligned word, so reading the other side's needs no lock. */
    uint8_t rx_ring[RX_SIZE];
    volatile uint32_t rx_head, rx_tail;
    uint8_t tx_ring[TX_SIZE];
    uint32_t tx_head, tx_tail; /* the loop alone touches TX */
    uint32_t tx_dropped;
    bool open;
} Uart;

/* Zeroed (.bss): an initializer would put the rings in the load image too. */
static Uart uarts[2];

/* QEMU mps2.c: uartbase[] is 0x40004000 for UART0, then one 4 KiB page per UART up to UART3. */
static inline volatile uint32_t *reg(const Uart *u, uint32_t offset)
{
    const uint32_t base = 0x40004000u + 0x1000u * (uint32_t)(u - uarts);
    return (volatile uint32_t *)(base + offset);
}

void flight_uart_init(FlightUartPort port, uint32_t baud)
{
    Uart *u = &uarts[port];
    uint32_t div = baud > 0u ? (uint32_t)FLIGHT_SYSCLK_HZ / baud : BAUDDIV_MIN;
    *reg(u, REG_CTRL) = 0u;
    *reg(u, REG_BAUDDIV) = div < BAUDDIV_MIN ? BAUDDIV_MIN : div;
    *reg(u, REG_STATE) = STATE_RXOVERRUN; /* write-one-to-clear */
    u->rx_head = u->rx_tail = 0u;
    u->tx_head = u->tx_tail = 0u;
    u->open = true;
    *reg(u, REG_CTRL) = CTRL_TX_EN | CTRL_RX_EN | CTRL_RX_INTEN;
}

static void rx_isr(Uart *u)
{
    for (;;) {
        /* Clear the interrupt before looking at RX-full: a byte landing after the look raises it
         * again, so none is left waiting with the interrupt low. */
        *reg(u, REG_INTSTATUS) = INT_RX;
        if ((*reg(u, REG_STATE) & STATE_RXFULL) == 0u) {
            return;
        }
        uint32_t head = u->rx_head;
        if (head - u->rx_tail >= RX_SIZE) {
            *reg(u, REG_CTRL) = CTRL_TX_EN | CTRL_RX_EN; /* full: back-pressure, see above */
            return;
        }
        u->rx_ring[head & (RX_SIZE - 1u)] = (uint8_t)*reg(u, REG_DATA);
        __asm__ __volatile__("dmb" ::: "memory"); /* the byte before the index that publishes it */
        u->rx_head = head + 1u;
    }
}

void flight_uart0_rx_isr(void) { rx_isr(&uarts[FLIGHT_UART_GCS]); }
void flight_uart1_rx_isr(void) { rx_isr(&uarts[FLIGHT_UART_HIL]); }

size_t flight_uart_read(FlightUartPort port, uint8_t *dst, size_t cap)
{
    Uart *u = &uarts[port];
    uint32_t tail = u->rx_tail;
    const uint32_t head = u->rx_head;
    __asm__ __volatile__("dmb" ::: "memory");
    size_t n = 0;
    while (tail != head && n < cap) {
        dst[n++] = u->rx_ring[tail & (RX_SIZE - 1u)];
        tail++;
    }
    u->rx_tail = tail;
    if (u->open && (*reg(u, REG_CTRL) & CTRL_RX_INTEN) == 0u) {
        /* Room again: unmask; a byte left waiting in the register interrupts at once. */
        *reg(u, REG_CTRL) = CTRL_TX_EN | CTRL_RX_EN | CTRL_RX_INTEN;
    }
    return n;
}

bool flight_uart_pending(FlightUartPort port)
{
    const Uart *u = &uarts[port];
    return u->rx_head != u->rx_tail;
}

bool flight_uart_write(FlightUartPort port, const uint8_t *src, size_t n)
{
    Uart *u = &uarts[port];
    if (n > TX_SIZE - (u->tx_head - u->tx_tail)) {
        u->tx_dropped++;
        return false;
    }
    for (size_t i = 0; i < n; i++) {
        u->tx_ring[(u->tx_head + (uint32_t)i) & (TX_SIZE - 1u)] = src[i];
    }
    u->tx_head += (uint32_t)n;
    return true;
}

void flight_uart_service(void)
{
    for (int p = 0; p < 2; p++) {
        Uart *u = &uarts[p];
        while (u->open && u->tx_tail != u->tx_head && (*reg(u, REG_STATE) & STATE_TXFULL) == 0u) {
            *reg(u, REG_DATA) = u->tx_ring[u->tx_tail & (TX_SIZE - 1u)];
            u->tx_tail++;
        }
    }
}

uint32_t flight_uart_tx_dropped(FlightUartPort port) { return uarts[port].tx_dropped; }
