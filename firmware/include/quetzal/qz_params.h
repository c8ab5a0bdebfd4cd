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

/* Link and failsafe settings the parameters also carry (the node reads them). */
typedef struct {
    float failsafe_timeout_s;     /* link loss: no ground heartbeat/MANUAL_CONTROL for this long */
    float rate_hz[16];            /* telemetry rates by QzTelemetryStream (qz_link.h), Hz; 0: off */
} QzLinkSettings;

/* FS_LINK_TIMEOUT 0.5 s, FS_LINK_ACTION disarm, motor test at most 20 % for 5 s, HEARTBEAT 1 Hz,
 * SYS_STATUS 1 Hz, ATTITUDE 10 Hz, the other streams 1-5 Hz (docs/parameters.md). */
QzLinkSettings qz_link_default_settings(void);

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
 * load fills values[0..n) with the saved set and returns the number of values loaded (0: none
 * saved, the defaults stay; a negative value: the store failed). save writes the whole set and
 * returns 0 on success. Either pointer may be NULL.
 */
typedef struct {
    void *ctx;
    int (*load)(void *ctx, float *values, size_t n);
    int (*save)(void *ctx, const float *values, size_t n);
} QzParamStore;

#endif
