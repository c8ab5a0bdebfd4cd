/*
 * The flight image's vector table. startup.c's table (at address 0, used for reset) serves the C
 * tests, which take no interrupts; this image needs SysTick and the UART0 RX interrupt (in HIL
 * mode UART1 RX instead of SysTick), so main()
 * points VTOR here before enabling either. Everything else still ends in startup.c's fault report
 * (exit status 128 + exception number), so a stray interrupt stops QEMU loudly instead of hanging.
 */
#include "flight_board.h"

#define SCB_VTOR (*(volatile uint32_t *)0xE000ED08u)
#define NVIC_ISER0 (*(volatile uint32_t *)0xE000E100u)
#define NVIC_IPR_BASE ((volatile uint8_t *)0xE000E400u)
#define SCB_SHPR3 (*(volatile uint32_t *)0xE000ED20u)

enum {
    SYSTEM_VECTORS = 16,
    /* The AN385/AN386 NVIC has 32 external lines (QEMU mps2.c: num-irq 32). */
    EXTERNAL_VECTORS = 32,
    /* UART0: RX on line 0, TX on line 1 (QEMU mps2.c: uartirq[0] and one greater). */
    IRQ_UART0_RX = 0,
    IRQ_UART1_RX = 2, /* mps2.c uartirq[1] */
};

/* From startup.c and mps2_an386.ld. */
extern uint32_t __stack_top__[];
void qz_reset_handler(void);
void qz_fault_report(const uint32_t *frame);

/* As startup.c's entry (which is static there): find the stacked frame, report, exit. */
__attribute__((naked)) static void fault_entry(void)
{
    __asm__ __volatile__("tst lr, #4\n\t"
                         "ite eq\n\t"
                         "mrseq r0, msp\n\t"
                         "mrsne r0, psp\n\t"
                         "b qz_fault_report");
}

typedef void (*Handler)(void);

typedef struct {
    uint32_t *initial_sp;
    Handler vector[SYSTEM_VECTORS + EXTERNAL_VECTORS - 1]; /* exception numbers 1.. */
} VectorTable;

/* VTOR needs the table aligned to its size rounded up to a power of two (48 words: 256 bytes).
 * Filled at run time: a const initializer would have to spell out all 48 entries (ISO C has no
 * range designators). */
__attribute__((aligned(256))) static VectorTable flight_vectors;

void flight_vectors_install(bool hil)
{
    flight_vectors.initial_sp = __stack_top__;
    flight_vectors.vector[0] = qz_reset_handler; /* 1 Reset (never taken through VTOR) */
    for (int i = 1; i < SYSTEM_VECTORS + EXTERNAL_VECTORS - 1; i++) {
        flight_vectors.vector[i] = fault_entry;
    }
    flight_vectors.vector[15 - 1] = flight_systick_isr;
    flight_vectors.vector[SYSTEM_VECTORS + IRQ_UART0_RX - 1] = flight_uart0_rx_isr;
    flight_vectors.vector[SYSTEM_VECTORS + IRQ_UART1_RX - 1] = flight_uart1_rx_isr;
    __asm__ __volatile__("dsb" ::: "memory"); /* the table written before VTOR points at it */
    SCB_VTOR = (uint32_t)(uintptr_t)&flight_vectors;
    __asm__ __volatile__("dsb\n\tisb" ::: "memory");
    /* The ticks run in thread mode, so either handler preempts them; between the two the UART
     * goes first (lower number), its holding register being one byte deep. Cortex-M4 parts
     * implement at least the top 3 priority bits, so 0x40 and 0x80 are distinct everywhere. */
    NVIC_IPR_BASE[IRQ_UART0_RX] = 0x40u;
    SCB_SHPR3 = (SCB_SHPR3 & 0x00FFFFFFu) | (0x80u << 24); /* SysTick */
    NVIC_IPR_BASE[IRQ_UART1_RX] = 0x40u;
    NVIC_ISER0 = (1u << IRQ_UART0_RX) | (hil ? 1u << IRQ_UART1_RX : 0u);
}
