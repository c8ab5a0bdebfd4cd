/*
 * The parameter store of the emulated board: the by-name image of qz_params_image_write, kept
 * in a file on the host through semihosting's file calls (QEMU opens it relative to its own
 * working directory). A board keeps the same image in a flash page instead; the image carries
 * its own CRC, so a torn write or an erased page reads as "nothing saved".
 *
 * The save goes to PATH.tmp and is renamed over PATH (the host's rename replaces atomically), so
 * QEMU stopped mid-save leaves the previous set, not half of each.
 */
#include <string.h>

#include "../semihost.h"
#include "flight_board.h"

enum {
    OPEN_RB = 1, /* fopen mode index: "r" 0, "rb" 1, ..., "w" 4, "wb" 5 */
    OPEN_WB = 5,
};

static int32_t semihost(uint32_t op, const void *args) { return (int32_t)qz_semihost(op, args); }

static int32_t file_open(const char *path, uint32_t mode)
{
    const uint32_t args[3] = {(uint32_t)(uintptr_t)path, mode, (uint32_t)strlen(path)};
    return semihost(QZ_SEMIHOST_OPEN, args);
}

static void file_close(int32_t handle)
{
    const uint32_t args[1] = {(uint32_t)handle};
    (void)semihost(QZ_SEMIHOST_CLOSE, args);
}

/* Read and write return the count of bytes NOT transferred. */
static int32_t file_transfer(uint32_t op, int32_t handle, const void *buf, size_t len)
{
    const uint32_t args[3] = {(uint32_t)handle, (uint32_t)(uintptr_t)buf, (uint32_t)len};
    return semihost(op, args);
}

static int load(void *ctx, float *values, size_t n)
{
    FlightParamFile *f = ctx;
    const int32_t h = file_open(f->path, OPEN_RB);
    if (h < 0) {
        f->loaded = 0; /* no file yet: the defaults stand */
        return 0;
    }
    const uint32_t flen[1] = {(uint32_t)h};
    int32_t size = semihost(QZ_SEMIHOST_FLEN, flen);
    if (size < 0 || (size_t)size > sizeof f->image) {
        size = (int32_t)sizeof f->image; /* too long to be an image: the CRC check refuses it */
    }
    const int32_t left = file_transfer(QZ_SEMIHOST_READ, h, f->image, (size_t)size);
    file_close(h);
    const size_t got = left >= 0 && left <= size ? (size_t)(size - left) : 0u;
    /* values[] comes filled with the defaults, which the parameters the image lacks keep. */
    QzParamsImageReport report;
    if (qz_params_image_read(f->image, got, values, n, &report) != QZ_OK) {
        f->loaded = -1; /* unreadable: the node warns and keeps the defaults */
        return -1;
    }
    f->loaded = (int)report.loaded;
    return (int)n;
}

static int save(void *ctx, const float *values, size_t n)
{
    FlightParamFile *f = ctx;
    size_t len = 0;
    if (qz_params_image_write(values, n, f->image, sizeof f->image, &len) != QZ_OK) {
        f->save_failures++;
        return -1;
    }
    const int32_t h = file_open(f->tmp_path, OPEN_WB);
    if (h < 0) {
        f->save_failures++;
        return -1;
    }
    const int32_t left = file_transfer(QZ_SEMIHOST_WRITE, h, f->image, len);
    file_close(h);
    const uint32_t rename[4] = {(uint32_t)(uintptr_t)f->tmp_path, (uint32_t)strlen(f->tmp_path),
                                (uint32_t)(uintptr_t)f->path, (uint32_t)strlen(f->path)};
    if (left != 0 || semihost(QZ_SEMIHOST_RENAME, rename) != 0) {
        f->save_failures++;
        return -1;
    }
    f->saves++;
    return 0;
}

QzParamStore flight_param_store(FlightParamFile *file, const char *path)
{
    memset(file, 0, sizeof *file);
    if (path == NULL || path[0] == '\0' || strlen(path) >= sizeof file->path) {
        return (QzParamStore){NULL, NULL, NULL, NULL, NULL};
    }
    strcpy(file->path, path);
    strcpy(file->tmp_path, path);
    strcat(file->tmp_path, ".tmp");
    return (QzParamStore){file, load, save, NULL, NULL}; /* no signing key on this image: no replay floor to keep */
}

void flight_semihost_print(const char *text) { (void)semihost(QZ_SEMIHOST_WRITE0, text); }

bool flight_semihost_arg(unsigned index, char *buf, size_t cap)
{
    char line[FLIGHT_PATH_MAX + 80];
    uint32_t args[2] = {(uint32_t)(uintptr_t)line, (uint32_t)sizeof line};
    if (cap == 0u || semihost(QZ_SEMIHOST_GET_CMDLINE, args) != 0) {
        return false;
    }
    line[args[1] < sizeof line ? args[1] : sizeof line - 1u] = '\0';
    /* Words are split at spaces: a path with spaces cannot be passed (run-flight.sh refuses one).
     * Word 0 is the program name. */
    const char *p = line;
    for (unsigned w = 0; w < index; w++) {
        while (*p != '\0' && *p != ' ') {
            p++;
        }
        while (*p == ' ') {
            p++;
        }
    }
    size_t n = 0;
    while (p[n] != '\0' && p[n] != ' ' && n + 1u < cap) {
        buf[n] = p[n];
        n++;
    }
    buf[n] = '\0';
    return n > 0u;
}
