/* The by-name parameter image (qz_params_image_*): its layout against hand-computed bytes, its CRC
 * against a table-driven CRC-32 written here (checked on the published "123456789" value), round
 * trips, images from another table (reordered, unknown and missing names), rejected values, damaged
 * images, and a node whose store is a flash page holding the image. */
#include "qz_node_test.h"

static Bench b;

enum { REC = QZ_PARAMS_IMAGE_RECORD, HDR = QZ_PARAMS_IMAGE_HEADER, PAGE = 4096, MAXREC = QZ_PARAMS_MAX + 4 };

/* Table-driven, a byte at a time, unlike the core's bitwise loop. */
static uint32_t ref_crc32(const uint8_t *p, size_t n)
{
    uint32_t table[256], crc = ~0u;
    for (uint32_t i = 0; i < 256u; i++) {
        table[i] = i;
        for (int k = 0; k < 8; k++) {
            table[i] = (table[i] >> 1) ^ ((table[i] & 1u) ? 0xEDB88320u : 0u);
        }
    }
    while (n-- > 0u) {
        crc = table[(crc ^ *p++) & 0xFFu] ^ (crc >> 8);
    }
    return ~crc;
}

static void put_le32(uint8_t *p, uint32_t u)
{
    for (unsigned k = 0; k < 4u; k++) {
        p[k] = (uint8_t)(u >> (8u * k));
    }
}

typedef struct { char name[QZ_PARAM_NAME_LEN + 1]; float value; } Rec;

/* An image as another firmware might have written it: any records, magic and version. */
static size_t build(uint8_t *out, const Rec *recs, size_t n, const char *magic, uint8_t version)
{
    const uint8_t head[8] = {(uint8_t)magic[0], (uint8_t)magic[1], (uint8_t)magic[2], (uint8_t)magic[3],
                             version, 0, (uint8_t)n, (uint8_t)(n >> 8)};
    memcpy(out, head, sizeof head);
    for (size_t j = 0; j < n; j++) {
        uint8_t *r = out + HDR + j * REC;
        uint32_t u;
        memcpy(&u, &recs[j].value, 4);
        strncpy((char *)r, recs[j].name, QZ_PARAM_NAME_LEN); /* NUL-pads */
        put_le32(r + QZ_PARAM_NAME_LEN, u);
    }
    put_le32(out + HDR + n * REC, ref_crc32(out, HDR + n * REC));
    return HDR + n * REC + 4;
}

static size_t idx(const char *name) { return (size_t)qz_params_find(name); }

static void defaults(float *v)
{
    QzParams p;
    qz_params_defaults(&p);
    memcpy(v, p.value, sizeof p.value);
}

/* The table's records at the defaults but for one value (set), without one (drop), with one more
 * (extra); shuffled when seed is not 0. */
static size_t image_from(uint8_t *img, const char *drop, const char *extra, const char *set, float value,
                         unsigned seed)
{
    Rec recs[MAXREC];
    float v[QZ_PARAMS_MAX];
    defaults(v);
    size_t m = 0;
    for (size_t i = 0; i < qz_params_count(); i++) {
        QzParamInfo info;
        qz_params_describe(i, &info);
        if (drop == NULL || strcmp(info.name, drop) != 0) {
            strcpy(recs[m].name, info.name);
            recs[m++].value = set != NULL && strcmp(info.name, set) == 0 ? value : v[i];
        }
    }
    if (extra != NULL) {
        strcpy(recs[m].name, extra);
        recs[m++].value = 1.0f;
    }
    for (size_t j = m - 1; seed != 0u && j > 0; j--) { /* Fisher-Yates */
        size_t k = (size_t)qz_test_uniform(&seed, 0.0f, (float)(j + 1));
        Rec t = recs[j];
        recs[j] = recs[k > j ? j : k];
        recs[k > j ? j : k] = t;
    }
    return build(img, recs, m, "QZPI", 1);
}

/* Reads img into the defaults (less any `keep`, preset to 7) and returns the report. */
static QzParamsImageReport read_into(const uint8_t *img, size_t len, float *v, const char *keep)
{
    defaults(v);
    if (keep != NULL) {
        v[idx(keep)] = 7.0f;
    }
    QzParamsImageReport r = {0, 0, 0, 0};
    QZ_CHECK(qz_params_image_read(img, len, v, qz_params_count(), &r) == QZ_OK);
    return r;
}

static void the_layout_and_the_crc_are_as_documented(void)
{
    QZ_CHECK(ref_crc32((const uint8_t *)"123456789", 9) == 0xCBF43926u);
    QzParams p;
    qz_params_defaults(&p);
    QZ_CHECK(qz_params_set(&p, 0, 0.5f) == QZ_OK && qz_params_set(&p, 1, -2.0f) == QZ_OK);
    uint8_t img[PAGE];
    size_t len = 0, n = qz_params_count();
    QZ_CHECK(qz_params_image_write(p.value, n, img, sizeof img, &len) == QZ_OK);
    QZ_CHECK(len == qz_params_image_size() && len == HDR + n * REC + 4u);
    QZ_CHECK(memcmp(img, "QZPI\x01\x00", 6) == 0 && img[6] == (n & 0xFFu) && img[7] == n >> 8);
    /* The first record: "CAL_GYRO_M00" NUL-padded to 16, then 0.5f = 0x3F000000 little-endian. */
    static const uint8_t rec0[20] = {'C', 'A', 'L', '_', 'G', 'Y', 'R', 'O', '_', 'M', '0', '0', 0, 0, 0, 0,
                                     0x00, 0x00, 0x00, 0x3F};
    static const uint8_t rec1_value[4] = {0x00, 0x00, 0x00, 0xC0}; /* -2.0f = 0xC0000000 */
    QZ_CHECK(memcmp(img + HDR, rec0, sizeof rec0) == 0);
    QZ_CHECK(memcmp(img + HDR + REC + QZ_PARAM_NAME_LEN, rec1_value, 4) == 0);
    /* A name of exactly 16 characters fills its field with no NUL, as MAVLink's param_id. */
    QZ_CHECK(memcmp(img + HDR + idx("MOT_TEST_MAX_THR") * REC, "MOT_TEST_MAX_THR", 16) == 0);
    uint8_t crc[4];
    put_le32(crc, ref_crc32(img, len - 4));
    QZ_CHECK(memcmp(img + len - 4, crc, 4) == 0);
}

static void defaults_and_a_modified_set_round_trip(void)
{
    size_t n = qz_params_count();
    QzParams p;
    qz_params_defaults(&p);
    for (int pass = 0; pass < 2; pass++) {
        if (pass == 1) { /* floats, an int32 and a zero */
            QZ_CHECK(qz_params_set(&p, idx("ESC_MAX_DUTY1"), 9.25f) == QZ_OK &&
                     qz_params_set(&p, idx("CTL_RATE_P_R"), 0.21f) == QZ_OK &&
                     qz_params_set(&p, idx("MIX_FRAME"), 1.0f) == QZ_OK &&
                     qz_params_set(&p, idx("SR_BATTERY"), 0.0f) == QZ_OK);
        }
        uint8_t img[PAGE];
        size_t len = 0;
        QZ_CHECK(qz_params_image_write(p.value, n, img, sizeof img, &len) == QZ_OK);
        float back[QZ_PARAMS_MAX];
        QzParamsImageReport r = read_into(img, len, back, "CTL_RATE_P_R"); /* the 7 is overwritten */
        QZ_CHECK(memcmp(back, p.value, n * sizeof(float)) == 0);
        QZ_CHECK(r.loaded == n && r.unknown == 0 && r.rejected == 0 && r.missing == 0);
    }
}

static void reordered_records_load_by_name(void)
{
    uint8_t img[PAGE];
    size_t len = image_from(img, NULL, NULL, "ESC_MIN_DUTY3", 5.75f, 2024u);
    QZ_CHECK(memcmp(img + HDR, "CAL_GYRO_M00", 12) != 0); /* the shuffle moved the first record */
    float v[QZ_PARAMS_MAX], want[QZ_PARAMS_MAX];
    defaults(want);
    want[idx("ESC_MIN_DUTY3")] = 5.75f;
    QzParamsImageReport r = read_into(img, len, v, NULL);
    QZ_CHECK(memcmp(v, want, sizeof v) == 0 && r.loaded == qz_params_count() && r.missing == 0);
}

static void unknown_missing_and_bad_records_are_counted_and_keep_the_callers_values(void)
{
    uint8_t img[PAGE];
    float v[QZ_PARAMS_MAX], d[QZ_PARAMS_MAX];
    size_t len = image_from(img, "ESC_MAX_DUTY2", "OLD_GAIN_X", "ESC_MAX_DUTY1", 8.0f, 0u);
    QzParamsImageReport r = read_into(img, len, v, "ESC_MAX_DUTY2");
    QZ_CHECK(r.unknown == 1 && r.missing == 1 && r.rejected == 0 && r.loaded == qz_params_count() - 1);
    QZ_CHECK_NEAR(v[idx("ESC_MAX_DUTY2")], 7.0, 0.0);
    QZ_CHECK_NEAR(v[idx("ESC_MAX_DUTY1")], 8.0, 0.0);
    const struct { const char *name; float value; } bad[] = { /* out of range, not whole, not finite */
        {"ESC_MAX_DUTY1", 95.0f}, {"MIX_FRAME", 0.5f}, {"FS_LINK_TIMEOUT", NAN}, {"CAL_GYRO_M00", INFINITY}};
    defaults(d);
    for (size_t c = 0; c < sizeof bad / sizeof bad[0]; c++) {
        len = image_from(img, NULL, NULL, bad[c].name, bad[c].value, 0u);
        r = read_into(img, len, v, NULL);
        QZ_CHECK(r.rejected == 1 && r.loaded == qz_params_count() - 1 && r.missing == 0);
        QZ_CHECK(memcmp(v, d, sizeof v) == 0);
    }
}

/* QZ_ERR_ARG with values[] and the report exactly as they were. */
static void check_refused(const uint8_t *img, size_t len)
{
    float v[QZ_PARAMS_MAX], sentinel[QZ_PARAMS_MAX];
    for (size_t i = 0; i < QZ_PARAMS_MAX; i++) {
        v[i] = sentinel[i] = -1234.5f + (float)i;
    }
    QzParamsImageReport r = {7, 7, 7, 7};
    QZ_CHECK(qz_params_image_read(img, len, v, qz_params_count(), &r) == QZ_ERR_ARG);
    QZ_CHECK(memcmp(v, sentinel, sizeof v) == 0 && r.loaded == 7 && r.unknown == 7 && r.rejected == 7 &&
             r.missing == 7);
}

static void damaged_images_read_as_nothing_saved(void)
{
    const Rec few[4] = {{"ESC_MAX_DUTY1", 8.0f}, {"MIX_FRAME", 1.0f}, {"BAT_V_REF", 11.0f},
                        {"ESC_MAX_DUTY1", 9.0f}}; /* a writer's bug: the first stands, this is rejected */
    uint8_t img[PAGE];
    float v[QZ_PARAMS_MAX];
    size_t len = build(img, few, 4, "QZPI", 1);
    QzParamsImageReport r = read_into(img, len, v, NULL);
    QZ_CHECK(r.loaded == 3 && r.rejected == 1 && r.missing == qz_params_count() - 3);
    QZ_CHECK_NEAR(v[idx("ESC_MAX_DUTY1")], 8.0, 0.0);
    for (size_t i = 0; i < 2 * len; i++) { /* every byte of the small image: one bit, then all bits */
        uint8_t mask = i < len ? 0x01u : 0xFFu;
        img[i % len] ^= mask;
        check_refused(img, len);
        img[i % len] ^= mask;
    }
    check_refused(img, len - 1); /* truncated */
    check_refused(img, 7);
    check_refused(img, build(img, few, 4, "QZPJ", 1)); /* each with its own, right CRC */
    check_refused(img, build(img, few, 4, "QZPI", 2));
    memset(img, 0xFF, sizeof img); /* an erased flash page */
    check_refused(img, sizeof img);
    build(img, few, 4, "QZPI", 1); /* the rest of a page after the image is not read */
    r = read_into(img, sizeof img, v, NULL);
    QZ_CHECK(r.loaded == 3);
}

static void bad_arguments_write_nothing(void)
{
    size_t need = qz_params_image_size(), n = qz_params_count(), len = 99;
    float v[QZ_PARAMS_MAX];
    defaults(v);
    uint8_t buf[PAGE], guard[PAGE];
    memset(buf, 0xA5, sizeof buf);
    memset(guard, 0xA5, sizeof guard);
    QZ_CHECK(qz_params_image_write(v, n, buf, need - 1, &len) == QZ_ERR_ARG); /* cap too small */
    QZ_CHECK(qz_params_image_write(v, n - 1, buf, sizeof buf, &len) == QZ_ERR_ARG &&
             qz_params_image_write(NULL, n, buf, sizeof buf, &len) == QZ_ERR_ARG &&
             qz_params_image_write(v, n, buf, sizeof buf, NULL) == QZ_ERR_ARG &&
             qz_params_image_write(v, n, NULL, sizeof buf, &len) == QZ_ERR_ARG);
    QZ_CHECK(memcmp(buf, guard, sizeof buf) == 0 && len == 99);
    QZ_CHECK(qz_params_image_write(v, n, buf, need, &len) == QZ_OK && len == need && buf[need] == 0xA5);
    QZ_CHECK(qz_params_image_read(buf, len, v, n - 1, NULL) == QZ_ERR_ARG &&
             qz_params_image_read(NULL, len, v, n, NULL) == QZ_ERR_ARG &&
             qz_params_image_read(buf, len, NULL, n, NULL) == QZ_ERR_ARG);
    QZ_CHECK(qz_params_image_read(buf, len, v, n, NULL) == QZ_OK); /* the report is optional */
}

/* A board's store: one flash page holding the image (erased: all 0xFF). */
typedef struct {
    uint8_t page[PAGE];
    QzParamsImageReport last;      /* what the last load found, for the port to log */
} FlashStore;

static int flash_load(void *ctx, float *values, size_t n)
{
    FlashStore *s = ctx;
    return qz_params_image_read(s->page, sizeof s->page, values, n, &s->last) == QZ_OK ? (int)n : 0;
}

static int flash_save(void *ctx, const float *values, size_t n)
{
    FlashStore *s = ctx;
    size_t len;
    return qz_params_image_write(values, n, s->page, sizeof s->page, &len) == QZ_OK ? 0 : -1;
}

static void a_node_saves_to_a_flash_page_and_a_fresh_node_loads_it(void)
{
    FlashStore store;
    memset(&store, 0xFF, sizeof store); /* an erased page */
    QzParamStore ps = {&store, flash_load, flash_save, NULL, NULL};
    QzParams d;
    qz_params_defaults(&d);
    bench_init_store(&b, &ps); /* nothing saved: the defaults */
    QZ_CHECK(memcmp(b.node.params.value, d.value, sizeof d.value) == 0);
    gcs_heartbeat(&b);
    gcs_param_set(&b, "ESC_MAX_DUTY1", 8.5f);
    bench_tick(&b);
    QZ_CHECK(memcmp(store.page, "QZPI", 4) == 0); /* saved */
    bench_init_store(&b, &ps);
    QZ_CHECK_NEAR(b.node.params.value[idx("ESC_MAX_DUTY1")], 8.5, 0.0);
    QZ_CHECK_NEAR(b.node.vehicle.settings.esc.max_duty_pct[0], 8.5, 0.0);
    QZ_CHECK(store.last.loaded == qz_params_count());
    /* A page from a firmware with another table: what it lacks stays at the default. */
    image_from(store.page, "ESC_MIN_DUTY2", "OLD_GAIN_X", "ESC_MAX_DUTY1", 8.25f, 7u);
    bench_init_store(&b, &ps);
    QZ_CHECK_NEAR(b.node.params.value[idx("ESC_MAX_DUTY1")], 8.25, 0.0);
    QZ_CHECK_NEAR(b.node.params.value[idx("ESC_MIN_DUTY2")], d.value[idx("ESC_MIN_DUTY2")], 0.0);
    QZ_CHECK(store.last.missing == 1 && store.last.unknown == 1);
    /* The node passed its live set in, so it saw no bad value to warn of. */
    bench_tick(&b);
    QZ_CHECK(b.n_frames > 0 && !bench_said(&b, "Bad stored params"));
}

int main(void)
{
    QZ_RUN(the_layout_and_the_crc_are_as_documented);
    QZ_RUN(defaults_and_a_modified_set_round_trip);
    QZ_RUN(reordered_records_load_by_name);
    QZ_RUN(unknown_missing_and_bad_records_are_counted_and_keep_the_callers_values);
    QZ_RUN(damaged_images_read_as_nothing_saved);
    QZ_RUN(bad_arguments_write_nothing);
    QZ_RUN(a_node_saves_to_a_flash_page_and_a_fresh_node_loads_it);
    QZ_TEST_EXIT();
}
