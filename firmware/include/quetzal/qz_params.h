/*
 * The parameter set: every tunable of the firmware (gyro and accelerometer
 * calibration, ESC limits, estimator settings, telemetry rates, failsafe
 * times) as one flat, named, range-checked table, the shape the MAVLink
 * parameter protocol and a flash store both want.
 *
 * One const table (qz_params.c) names each parameter (<= 16 characters, the
 * MAVLink limit), says which settings field it sets (`path`, e.g.
 * "gyro.cal_matrix[0][1]", the key used in `quetzal params` JSON), its type,
 * unit and range. Values live in QzParams; qz_params_apply turns them into
 * the settings the modules take.
 */
#ifndef QZ_PARAMS_H
#define QZ_PARAMS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "qz_status.h"
#include "qz_vehicle.h"

/* Room for the table; qz_params.c checks at compile time that the table fits. */
#define QZ_PARAMS_MAX 160
#define QZ_PARAM_NAME_LEN 16

typedef enum {
    QZ_PARAM_FLOAT = 0,           /* MAV_PARAM_TYPE_REAL32 */
    QZ_PARAM_INT32 = 1            /* MAV_PARAM_TYPE_INT32; values are whole numbers held in a float
                                     slot, exact up to 2^24 */
} QzParamType;

typedef struct {
    const char *name;             /* NUL-terminated, <= QZ_PARAM_NAME_LEN characters */
    const char *path;             /* the settings field it sets, as in `quetzal params` JSON */
    const char *unit;             /* SI unit or "" (a count, a flag, an enum) */
    QzParamType type;
    float min_value;
    float max_value;
    float default_value;
} QzParamInfo;

typedef struct {
    float value[QZ_PARAMS_MAX];   /* by table index */
} QzParams;

/* The range of each link setting, declared once: qz_link_check_settings checks against these, and
 * the parameter table offers the same bounds to the ground station (FS_LINK_TIMEOUT, SR_*). The
 * heartbeat never stops (a ground station takes a silent vehicle for lost); the other streams
 * start at 0, off. */
#define QZ_LINK_TIMEOUT_MIN_S 0.1f
#define QZ_LINK_TIMEOUT_MAX_S 60.0f
#define QZ_LINK_HEARTBEAT_MIN_HZ 0.2f
#define QZ_LINK_HEARTBEAT_MAX_HZ 10.0f
#define QZ_LINK_STREAM_MAX_HZ 50.0f

/* Link and failsafe settings the parameters also carry (the node reads them). */
typedef struct {
    float failsafe_timeout_s;     /* ground station loss: no heartbeat or MANUAL_CONTROL for this long (a
                                     few periods of the 1 Hz heartbeat every ground station sends) */
    float command_timeout_s;      /* pilot command loss: MANUAL_CONTROL, flowing while armed, stopped for
                                     this long (a joystick sends at 10 Hz or more, like RC) */
    float rate_hz[16];            /* telemetry rates by QzTelemetryStream (qz_link.h), Hz; 0: off */
} QzLinkSettings;

/* FS_LINK_TIMEOUT 3 s, FS_CMD_TIMEOUT 0.5 s, FS_LINK_ACTION and FS_CMD_ACTION disarm, motor test at most 20 % for 5 s, HEARTBEAT 1 Hz,
 * SYS_STATUS 1 Hz, ATTITUDE 10 Hz, the other streams 1-5 Hz (docs/parameters.md). */
QzLinkSettings qz_link_default_settings(void);

/* QZ_ERR_ARG when a setting is not finite or outside its QZ_LINK_* range above (the rates of the
 * QZ_STREAM_COUNT streams; the rest of rate_hz is not used). */
QzStatus qz_link_check_settings(const QzLinkSettings *settings);

/* Number of parameters in the table. */
size_t qz_params_count(void);

/* QZ_ERR_ARG when index >= qz_params_count() or info is NULL. */
QzStatus qz_params_info(size_t index, QzParamInfo *info);

/* As qz_params_info without the default (default_value is NaN): the default is read out of the
 * modules' default settings, which is far more work than the table row (PARAM_VALUE needs no default). */
QzStatus qz_params_describe(size_t index, QzParamInfo *info);

/* Table index of a name (exact match, at most QZ_PARAM_NAME_LEN characters compared); -1 if none. */
int qz_params_find(const char *name);

/* Every parameter at its default: the values of qz_vehicle_default_settings() and
 * qz_link_default_settings(), so a default parameter set flies exactly as the default vehicle. */
void qz_params_defaults(QzParams *params);

/* Range- and type-checked set: QZ_ERR_ARG (value unchanged) when index is out of range, the
 * value is not finite, outside [min, max], or not a whole number for an INT32 parameter. */
QzStatus qz_params_set(QzParams *params, size_t index, float value);

/* The settings the parameters describe. QZ_ERR_ARG when the combination is refused by a module
 * (the modules' own init checks), outputs untouched then. */
QzStatus qz_params_apply(const QzParams *params, QzVehicleSettings *vehicle, QzLinkSettings *link);

/*
 * The port's persistence (flash on a board, an atomically written file in the SITL).
 * load gets values[0..n) filled with the live (default) set, fills in the saved set and returns
 * the number of values loaded (0: none saved, the defaults stay; a negative value: the store
 * failed); a flash store does it by name with qz_params_image_read below. save writes the whole set and
 * returns 0 on success. Either pointer may be NULL.
 */
typedef struct {
    void *ctx;
    int (*load)(void *ctx, float *values, size_t n);
    int (*save)(void *ctx, const float *values, size_t n);
    /* MAVLink 2 signing's replay floor, kept across restarts as the signing specification expects:
     * the newest timestamp the link accepted (10 us units since 2015-01-01). load_sign_time returns
     * 0 and sets *timestamp_10us (0: none stored), or a negative value when the store failed;
     * save_sign_time returns 0 on success. The node saves it at a bounded rate (docs/link.md).
     * Either may be NULL: then a signed frame captured before a restart can be replayed after it. */
    int (*load_sign_time)(void *ctx, uint64_t *timestamp_10us);
    int (*save_sign_time)(void *ctx, uint64_t timestamp_10us);
} QzParamStore;

/*
 * A by-name, checksummed image of a parameter set, for a store that keeps raw bytes (a flash
 * page): a firmware whose table gained, lost or reordered parameters still loads each saved value
 * into the parameter of the same name. Layout (docs/parameters.md), every number little-endian:
 *   0  "QZPI"   4  version (QZ_PARAMS_IMAGE_VERSION)   5  reserved, 0   6  record count (u16)
 *   8  records: name (QZ_PARAM_NAME_LEN bytes, NUL-padded), value (IEEE-754 float32)
 *   then the CRC-32 (zlib's: reflected 0x04C11DB7, init and xorout 0xFFFFFFFF) of all before it.
 */
#define QZ_PARAMS_IMAGE_MAGIC 0x49505A51   /* "QZPI" read as a little-endian u32 */
#define QZ_PARAMS_IMAGE_VERSION 1
#define QZ_PARAMS_IMAGE_HEADER 8
#define QZ_PARAMS_IMAGE_RECORD 20
#define QZ_PARAMS_IMAGE_CRC 4

/* What qz_params_image_read did with a valid image. */
typedef struct {
    uint16_t loaded;              /* records whose value was taken */
    uint16_t unknown;             /* records with a name this firmware does not have */
    uint16_t rejected;            /* known names whose value failed qz_params_set's checks, or
                                     a second record of a name already seen */
    uint16_t missing;             /* table parameters the image does not carry (values kept) */
} QzParamsImageReport;

/* Bytes an image of the current table takes. */
size_t qz_params_image_size(void);

/* Writes values[0..n) (n == qz_params_count()) as an image into buf and its length into *len.
 * QZ_ERR_ARG, nothing written, when an argument is NULL, n is wrong or cap < qz_params_image_size(). */
QzStatus qz_params_image_write(const float *values, size_t n, uint8_t *buf, size_t cap, size_t *len);

/* Reads an image from buf (len may run past it: the rest of a flash page is ignored) into
 * values[0..n) (n == qz_params_count()), matching records by name. QZ_ERR_ARG with values and
 * *report untouched for a bad argument, or a wrong magic, version, length or CRC (a torn or
 * erased page: nothing saved). Otherwise each value that passes qz_params_set's checks is taken;
 * every other parameter keeps what values[] held, so pass the defaults in. report may be NULL. */
QzStatus qz_params_image_read(const uint8_t *buf, size_t len, float *values, size_t n,
                              QzParamsImageReport *report);

#endif
