/*
 * The Cortex-M4 benchmark's clock (bench_m4.c): SysTick counts QEMU's virtual time, which with
 * `-icount shift=0` advances one nanosecond per instruction; bench_per_count, calibrated at start
 * on a loop of known length, turns counts into instructions. Shared by the two halves of the bench.
 */
#ifndef BENCH_M4_H
#define BENCH_M4_H

#include <stdint.h>

enum { N = 2000 };                  /* calls per measured loop */

extern double bench_per_count;      /* instructions per SysTick count */
extern volatile float bench_sink;   /* results written here are not optimised away */

uint32_t bench_now(void);
uint32_t bench_elapsed(uint32_t t0, uint32_t t1);
double bench_insn(uint32_t t0, uint32_t t1, int calls);

/* The firmware tick as flown (bench_m4_flight.c); 0, or 1 if the vehicle did not fly. */
int bench_flight(void);

#endif
