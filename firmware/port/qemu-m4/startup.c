/*
 * Bare-metal start-up for QEMU's mps2-an386 (Cortex-M4F): vector table, reset
 * handler and a fault handler that reports and exits, so the core's C tests
 * run as ordinary programs with newlib + semihosting (rdimon) for stdio and
 * the exit status. Linked with mps2_an386.ld and -nostartfiles.
 */
#include <stdint.h>
#include <stdlib.h>

#include "semihost.h"

/* From mps2_an386.ld. */
extern uint32_t __data_start__[];
extern uint32_t __data_end__[];
extern uint32_t __data_load__[];
extern uint32_t __bss_start__[];
extern uint32_t __bss_end__[];
extern uint32_t __stack_top__[];

/* From librdimon: opens the semihosting stdin/stdout/stderr handles. */
extern void initialise_monitor_handles(void);
/* From newlib: runs the .preinit_array/.init_array constructors and _init. */
extern void __libc_init_array(void);
extern int main(void);

void qz_reset_handler(void);
void qz_fault_report(const uint32_t *frame);
void _init(void);
void _fini(void);

/*
 * newlib's constructor and exit code call _init/_fini, which crti.o/crtn.o
 * would provide; -nostartfiles drops those with rdimon's crt0, and a C
 * program has nothing to put in them.
 */
void _init(void)
{
}

void _fini(void)
{
}

#define QZ_SCB_CPACR (*(volatile uint32_t *)0xE000ED88u)
#define QZ_SCB_CFSR (*(volatile uint32_t *)0xE000ED28u)
#define QZ_SCB_HFSR (*(volatile uint32_t *)0xE000ED2Cu)

enum {
    QZ_ADP_STOPPED_APPLICATION_EXIT = 0x20026,
    /* Exit status after an exception, as a shell reports a signal: 128 + number. */
    QZ_FAULT_STATUS_BASE = 128,
};

uint32_t qz_semihost(uint32_t op, const void *arg)
{
    uint32_t result;
    __asm__ __volatile__("mov r0, %1\n\t"
                         "mov r1, %2\n\t"
                         "bkpt 0xab\n\t"
                         "mov %0, r0"
                         : "=r"(result)
                         : "r"(op), "r"(arg)
                         : "r0", "r1", "memory");
    return result;
}

/* Writes "0x" and 8 hex digits of v at p; returns the position after them. */
static char *qz_put_hex(char *p, uint32_t v)
{
    static const char digits[] = "0123456789abcdef";
    *p++ = '0';
    *p++ = 'x';
    for (int shift = 28; shift >= 0; shift -= 4) {
        *p++ = digits[(v >> shift) & 0xFu];
    }
    return p;
}

static char *qz_put_str(char *p, const char *s)
{
    while (*s != '\0') {
        *p++ = *s++;
    }
    return p;
}

/*
 * Called with the exception's stacked frame (r0-r3, r12, lr, pc, xpsr). It
 * talks to semihosting directly rather than through printf: newlib's state
 * may be what the fault broke. The stacked pc is the faulting instruction.
 */
void qz_fault_report(const uint32_t *frame)
{
    static const char *const names[16] = {
        "?", "Reset", "NMI", "HardFault", "MemManage", "BusFault", "UsageFault", "?",
        "?", "?", "?", "SVCall", "DebugMonitor", "?", "PendSV", "SysTick",
    };
    uint32_t ipsr;
    __asm__ __volatile__("mrs %0, ipsr" : "=r"(ipsr));
    uint32_t number = ipsr & 0x1FFu;

    char msg[160];
    char *p = qz_put_str(msg, "qemu-m4: fatal exception ");
    p = qz_put_str(p, number < 16u ? names[number] : "IRQ");
    p = qz_put_str(p, " pc=");
    p = qz_put_hex(p, frame[6]);
    p = qz_put_str(p, " lr=");
    p = qz_put_hex(p, frame[5]);
    p = qz_put_str(p, " cfsr=");
    p = qz_put_hex(p, QZ_SCB_CFSR);
    p = qz_put_str(p, " hfsr=");
    p = qz_put_hex(p, QZ_SCB_HFSR);
    p = qz_put_str(p, "\n");
    *p = '\0';
    qz_semihost(QZ_SEMIHOST_WRITE0, msg);

    const uint32_t block[2] = {QZ_ADP_STOPPED_APPLICATION_EXIT, QZ_FAULT_STATUS_BASE + number};
    qz_semihost(QZ_SEMIHOST_EXIT_EXTENDED, block);
    for (;;) {
    }
}

/*
 * Every exception but reset lands here. Bit 2 of EXC_RETURN (in lr) says
 * which stack the frame was pushed on; naked so nothing touches the stack
 * before it is read.
 */
__attribute__((naked)) static void qz_fault_entry(void)
{
    __asm__ __volatile__("tst lr, #4\n\t"
                         "ite eq\n\t"
                         "mrseq r0, msp\n\t"
                         "mrsne r0, psp\n\t"
                         "b qz_fault_report");
}

void qz_reset_handler(void)
{
    /* CP10 and CP11 full access before any instruction touches an s-register;
     * the barriers make the new CPACR visible to the next instructions. */
    QZ_SCB_CPACR |= 0xFu << 20;
    __asm__ __volatile__("dsb\n\tisb" ::: "memory");

    /* gcc may turn these loops into memcpy/memset calls; newlib's versions
     * use neither .data nor .bss, so that is safe this early. */
    for (uint32_t *dst = __data_start__, *src = __data_load__; dst < __data_end__;) {
        *dst++ = *src++;
    }
    for (uint32_t *dst = __bss_start__; dst < __bss_end__;) {
        *dst++ = 0u;
    }

    initialise_monitor_handles();
    __libc_init_array();
    /* exit() flushes stdio, then rdimon's _exit hands the status to QEMU. */
    exit(main());
}

typedef void (*QzHandler)(void);

/*
 * The 16 system exceptions only: this port enables no interrupt, so the
 * board's IRQ vectors can never be taken.
 */
struct QzVectorTable {
    uint32_t *initial_sp;
    QzHandler exceptions[15]; /* exception numbers 1..15 */
};

__attribute__((section(".isr_vector"), used)) static const struct QzVectorTable qz_vectors = {
    .initial_sp = __stack_top__,
    .exceptions = {
        qz_reset_handler, /* 1 Reset */
        qz_fault_entry,   /* 2 NMI */
        qz_fault_entry,   /* 3 HardFault */
        qz_fault_entry,   /* 4 MemManage */
        qz_fault_entry,   /* 5 BusFault */
        qz_fault_entry,   /* 6 UsageFault */
        0, 0, 0, 0,       /* 7-10 reserved */
        qz_fault_entry,   /* 11 SVCall */
        qz_fault_entry,   /* 12 DebugMonitor */
        0,                /* 13 reserved */
        qz_fault_entry,   /* 14 PendSV */
        qz_fault_entry,   /* 15 SysTick */
    },
};
