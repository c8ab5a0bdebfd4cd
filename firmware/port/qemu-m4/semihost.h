/*
 * Angel semihosting on the emulated board (QEMU: -semihosting-config enable=on): the one call
 * every port file shares. startup.c uses it for the exit status and fault reports, the flight
 * image for its boot line and its parameter file on the host.
 */
#ifndef QZ_SEMIHOST_H
#define QZ_SEMIHOST_H

#include <stdint.h>

/* Operation numbers of the Arm semihosting specification. */
enum {
    QZ_SEMIHOST_OPEN = 0x01,
    QZ_SEMIHOST_CLOSE = 0x02,
    QZ_SEMIHOST_WRITE0 = 0x04,
    QZ_SEMIHOST_WRITE = 0x05,
    QZ_SEMIHOST_READ = 0x06,
    QZ_SEMIHOST_FLEN = 0x0C,
    QZ_SEMIHOST_RENAME = 0x0F,
    QZ_SEMIHOST_GET_CMDLINE = 0x15,
    QZ_SEMIHOST_EXIT_EXTENDED = 0x20,
};

/* One call: QEMU traps BKPT 0xAB in Thumb state; op in r0, the argument block in r1, the result
 * back in r0 (startup.c). */
uint32_t qz_semihost(uint32_t op, const void *arg);

#endif
