/*
 * The IMU tick: SysTick, clocked by the core's 25 MHz (CLKSOURCE = processor clock), interrupts
 * once per IMU period; the ISR only counts. The loop turns the count into the tick's time, so
 * every time it hands the node is a whole number of periods after the last change of period:
 * no drift over a long session, and no two ticks at the same microsecond however late the loop
 * runs them. On a board whose IMU has a data-ready line, that line's interrupt takes SysTick's
 * place and the sample's time is read from a free-running timer.
 */
#include "flight_board.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

enum {
    CSR_ENABLE = 1u << 0,
    CSR_TICKINT = 1u << 1,
    CSR_CLKSOURCE_CPU = 1u << 2,
    RVR_MAX = 0x00FFFFFFu,
};

static volatile uint32_t ticks;    /* SysTick interrupts since the period was last set */
static uint32_t taken;             /* of those, the ticks the loop has run */
static uint32_t period;            /* cycles */
static uint64_t base_cycles;       /* time of tick 0 of this period, cycles since boot */

void flight_systick_isr(void) { ticks++; }

void flight_tick_start(uint32_t period_cycles)
{
    if (period_cycles < 2u) {
        period_cycles = 2u;
    }
    if (period_cycles > RVR_MAX + 1u) {
        period_cycles = RVR_MAX + 1u;
    }
    __asm__ __volatile__("cpsid i" ::: "memory");
    /* Tick 0 of the new period is the last tick run under the old one. */
    base_cycles += (uint64_t)taken * period;
    SYST_CSR = 0u;
    SYST_RVR = period_cycles - 1u;
    SYST_CVR = 0u; /* any write: reload now, so the first period is a whole one */
    ticks = 0u;
    taken = 0u;
    period = period_cycles;
    SYST_CSR = CSR_ENABLE | CSR_TICKINT | CSR_CLKSOURCE_CPU;
    __asm__ __volatile__("cpsie i" ::: "memory");
}

uint64_t flight_tick_wait(uint32_t max_late, uint32_t *skipped)
{
    /* Interrupts masked between the look at the count and WFI: a tick arriving in between would
     * otherwise be slept through. A masked interrupt still ends WFI (ARMv7-M: WFI wakes on any
     * pending exception that PRIMASK alone keeps from being taken); it is taken at cpsie. */
    for (;;) {
        __asm__ __volatile__("cpsid i" ::: "memory");
        const uint32_t now = ticks;
        if (now != taken) {
            __asm__ __volatile__("cpsie i" ::: "memory");
            if (now - taken > max_late) {
                *skipped += now - taken - 1u;
                taken = now - 1u;
            }
            break;
        }
        __asm__ __volatile__("wfi" ::: "memory");
        __asm__ __volatile__("cpsie i" ::: "memory");
        flight_uart_service(); /* woken by received bytes too: keep the transmitter busy */
    }
    taken++;
    return (base_cycles + (uint64_t)taken * period) / FLIGHT_CYCLES_PER_US;
}
