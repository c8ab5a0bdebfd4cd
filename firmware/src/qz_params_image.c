/*
 * The parameter image (qz_params.h): the set by name, with a CRC, as a board's flash store keeps
 * it. Names rather than table indices because a firmware upgrade may add or reorder parameters,
 * and an index-keyed page would then load a motor limit into a gain. Every multi-byte number is
 * assembled with shifts, so an image written on one host reads the same on any other.
 */
#include "quetzal/qz_params.h"

#include <string.h>

/* Reflected form of the IEEE 802.3 polynomial 0x04C11DB7. */
#define CRC32_POLY_REFLECTED 0xEDB88320u

/* Bitwise, without a table: it runs once at boot and once per save, and a 1 KiB table would be
 * flash spent for nothing. */
static uint32_t crc32_ieee(const uint8_t *p, size_t n)
{
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        crc ^= p[i];
        for (int k = 0; k < 8; k++) {
            uint32_t lsb = crc & 1u;
            crc >>= 1;
            if (lsb != 0u) {
                crc ^= CRC32_POLY_REFLECTED;
            }
        }
    }
    return crc ^ 0xFFFFFFFFu;
}

static void put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((v >> 8) & 0xFFu);
    p[2] = (uint8_t)((v >> 16) & 0xFFu);
    p[3] = (uint8_t)((v >> 24) & 0xFFu);
}

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

/* The float's bit pattern as an integer, so the byte order is the image's, not the host's. */
static uint32_t float_bits(float x)
{
    uint32_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

static float bits_float(uint32_t u)
{
    float x;
    memcpy(&x, &u, sizeof x);
    return x;
}

static size_t image_size_for(size_t records)
{
    return QZ_PARAMS_IMAGE_HEADER + records * QZ_PARAMS_IMAGE_RECORD + QZ_PARAMS_IMAGE_CRC;
}

size_t qz_params_image_size(void) { return image_size_for(qz_params_count()); }

QzStatus qz_params_image_write(const float *values, size_t n, uint8_t *buf, size_t cap, size_t *len)
{
    size_t count = qz_params_count();
    size_t size = image_size_for(count);
    if (values == NULL || buf == NULL || len == NULL || n != count || cap < size || count > UINT16_MAX) {
        return QZ_ERR_ARG;
    }
    put_u32(buf, QZ_PARAMS_IMAGE_MAGIC);
    buf[4] = QZ_PARAMS_IMAGE_VERSION;
    buf[5] = 0u;
    buf[6] = (uint8_t)(count & 0xFFu);
    buf[7] = (uint8_t)((count >> 8) & 0xFFu);
    uint8_t *rec = buf + QZ_PARAMS_IMAGE_HEADER;
    for (size_t i = 0; i < count; i++, rec += QZ_PARAMS_IMAGE_RECORD) {
        QzParamInfo info;
        (void)qz_params_describe(i, &info); /* i < count: cannot fail */
        /* NUL-padded, and unterminated at exactly QZ_PARAM_NAME_LEN characters, as MAVLink's param_id. */
        size_t k = 0;
        for (; k < QZ_PARAM_NAME_LEN && info.name[k] != '\0'; k++) {
            rec[k] = (uint8_t)info.name[k];
        }
        for (; k < QZ_PARAM_NAME_LEN; k++) {
            rec[k] = 0u;
        }
        put_u32(rec + QZ_PARAM_NAME_LEN, float_bits(values[i]));
    }
    put_u32(rec, crc32_ieee(buf, size - QZ_PARAMS_IMAGE_CRC));
    *len = size;
    return QZ_OK;
}

/* The image's record count when buf holds a whole, intact image; -1 otherwise. */
static long valid_records(const uint8_t *buf, size_t len)
{
    if (len < image_size_for(0u) || get_u32(buf) != QZ_PARAMS_IMAGE_MAGIC ||
        buf[4] != QZ_PARAMS_IMAGE_VERSION) {
        return -1;
    }
    size_t records = (size_t)buf[6] | ((size_t)buf[7] << 8);
    size_t size = image_size_for(records);
    if (len < size) {
        return -1;
    }
    size_t body = size - QZ_PARAMS_IMAGE_CRC;
    if (crc32_ieee(buf, body) != get_u32(buf + body)) {
        return -1;
    }
    return (long)records;
}

QzStatus qz_params_image_read(const uint8_t *buf, size_t len, float *values, size_t n,
                              QzParamsImageReport *report)
{
    size_t count = qz_params_count();
    if (buf == NULL || values == NULL || n != count || count > QZ_PARAMS_MAX) {
        return QZ_ERR_ARG;
    }
    long records = valid_records(buf, len);
    if (records < 0) {
        return QZ_ERR_ARG;
    }
    /* qz_params_set on a candidate holds every value to the checks a PARAM_SET gets, and values[]
     * changes only at the end, all at once. */
    QzParams cand;
    memset(&cand, 0, sizeof cand);
    memcpy(cand.value, values, count * sizeof *values);
    uint8_t seen[(QZ_PARAMS_MAX + 7) / 8];
    memset(seen, 0, sizeof seen);
    QzParamsImageReport r = {0u, 0u, 0u, 0u};
    const uint8_t *rec = buf + QZ_PARAMS_IMAGE_HEADER;
    for (long j = 0; j < records; j++, rec += QZ_PARAMS_IMAGE_RECORD) {
        char name[QZ_PARAM_NAME_LEN + 1];
        memcpy(name, rec, QZ_PARAM_NAME_LEN);
        name[QZ_PARAM_NAME_LEN] = '\0';
        int index = name[0] != '\0' ? qz_params_find(name) : -1;
        if (index < 0) {
            r.unknown++;
            continue;
        }
        size_t i = (size_t)index;
        uint8_t bit = (uint8_t)(1u << (i & 7u));
        /* A second record of one name is a writer's bug: the first one stands. */
        if ((seen[i / 8u] & bit) != 0u ||
            qz_params_set(&cand, i, bits_float(get_u32(rec + QZ_PARAM_NAME_LEN))) != QZ_OK) {
            r.rejected++;
        } else {
            r.loaded++;
        }
        seen[i / 8u] = (uint8_t)(seen[i / 8u] | bit);
    }
    for (size_t i = 0; i < count; i++) {
        if ((seen[i / 8u] & (1u << (i & 7u))) == 0u) {
            r.missing++;
        }
    }
    memcpy(values, cand.value, count * sizeof *values);
    if (report != NULL) {
        *report = r;
    }
    return QZ_OK;
}
