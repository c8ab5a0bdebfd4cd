/*
 * The parameter table (see qz_params.h, docs/parameters.md).
 *
 * Each entry says where its value lives (an offset into QzVehicleSettings or QzLinkSettings and
 * the C type there), so the table has no default column: defaults are read out of
 * qz_vehicle_default_settings() and qz_link_default_settings(), and the modules' own defaults
 * stay the one source of truth.
 */
#include "quetzal/qz_params.h"
#include "quetzal/qz_units.h"

#include "quetzal/qz_link.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

typedef enum { TO_VEHICLE = 0, TO_LINK = 1 } Target;
typedef enum { CT_FLOAT = 0, CT_UINT = 1, CT_ENUM = 2, CT_BOOL = 3 } CType;

typedef struct {
    const char *name;
    const char *path;
    const char *unit;
    float min_value;
    float max_value;
    uint8_t target;   /* Target */
    uint8_t ctype;    /* CType */
    uint8_t size;     /* bytes of the field (enums are 1 byte on arm-none-eabi) */
    uint16_t offset;  /* into QzVehicleSettings or QzLinkSettings */
} Entry;

#define FIELD_SIZE(type, field) ((uint8_t)sizeof(((type *)0)->field))
#define VF(name, field, unit, lo, hi) \
    {name, #field, unit, lo, hi, TO_VEHICLE, CT_FLOAT, FIELD_SIZE(QzVehicleSettings, field), \
     (uint16_t)offsetof(QzVehicleSettings, field)}
#define VI(name, field, ct, lo, hi) \
    {name, #field, "", lo, hi, TO_VEHICLE, ct, FIELD_SIZE(QzVehicleSettings, field), \
     (uint16_t)offsetof(QzVehicleSettings, field)}
#define LF(name, field, unit, lo, hi) \
    {name, "link." #field, unit, lo, hi, TO_LINK, CT_FLOAT, FIELD_SIZE(QzLinkSettings, field), \
     (uint16_t)offsetof(QzLinkSettings, field)}
#define LI(name, field, ct, lo, hi) \
    {name, "link." #field, "", lo, hi, TO_LINK, ct, FIELD_SIZE(QzLinkSettings, field), \
     (uint16_t)offsetof(QzLinkSettings, field)}

/* The analog front end of one sensor (qz_gyro): calibration matrix and bias, zero-rate output,
 * sensitivity (of either sign; qz_gyro_check_settings also refuses magnitudes under
 * QZ_GYRO_SENSITIVITY_MIN, which a row cannot leave out), ADC reference and full scale, reading unit. */
#define CAL_M(P, s, i, j, name) VF(P name, s.cal_matrix[i][j], "", -QZ_GYRO_CAL_MATRIX_MAX, QZ_GYRO_CAL_MATRIX_MAX)
#define SENSOR(P, s, bias_unit, sens_unit)                                                        \
    CAL_M(P, s, 0, 0, "M00"), CAL_M(P, s, 0, 1, "M01"), CAL_M(P, s, 0, 2, "M02"),                \
    CAL_M(P, s, 1, 0, "M10"), CAL_M(P, s, 1, 1, "M11"), CAL_M(P, s, 1, 2, "M12"),                \
    CAL_M(P, s, 2, 0, "M20"), CAL_M(P, s, 2, 1, "M21"), CAL_M(P, s, 2, 2, "M22"),                \
    VF(P "B0", s.cal_bias[0], bias_unit, -QZ_GYRO_CAL_BIAS_MAX, QZ_GYRO_CAL_BIAS_MAX),            \
    VF(P "B1", s.cal_bias[1], bias_unit, -QZ_GYRO_CAL_BIAS_MAX, QZ_GYRO_CAL_BIAS_MAX),            \
    VF(P "B2", s.cal_bias[2], bias_unit, -QZ_GYRO_CAL_BIAS_MAX, QZ_GYRO_CAL_BIAS_MAX),            \
    VF(P "Z0", s.zero_rate_v[0], "V", 0.0f, QZ_GYRO_ZERO_RATE_MAX_V),                             \
    VF(P "Z1", s.zero_rate_v[1], "V", 0.0f, QZ_GYRO_ZERO_RATE_MAX_V),                             \
    VF(P "Z2", s.zero_rate_v[2], "V", 0.0f, QZ_GYRO_ZERO_RATE_MAX_V),                             \
    VF(P "S0", s.sensitivity_v_per_unit[0], sens_unit, -QZ_GYRO_SENSITIVITY_MAX, QZ_GYRO_SENSITIVITY_MAX), \
    VF(P "S1", s.sensitivity_v_per_unit[1], sens_unit, -QZ_GYRO_SENSITIVITY_MAX, QZ_GYRO_SENSITIVITY_MAX), \
    VF(P "S2", s.sensitivity_v_per_unit[2], sens_unit, -QZ_GYRO_SENSITIVITY_MAX, QZ_GYRO_SENSITIVITY_MAX), \
    VF(P "VREF", s.adc_vref_v, "V", QZ_GYRO_VREF_MIN_V, QZ_GYRO_VREF_MAX_V),                      \
    VI(P "FS", s.adc_full_scale, CT_UINT, (float)QZ_GYRO_FULL_SCALE_MIN, (float)QZ_GYRO_FULL_SCALE_MAX), \
    VF(P "UNIT", s.reading_unit_rad_s, "", QZ_GYRO_READING_UNIT_MIN, QZ_GYRO_READING_UNIT_MAX)

/* One parameter per axis of a roll/pitch/yaw triple: NAME_R, NAME_P, NAME_Y. */
#define CTL3(P, f, unit, lo, hi) \
    VF(P "R", f[0], unit, lo, hi), VF(P "P", f[1], unit, lo, hi), VF(P "Y", f[2], unit, lo, hi)

static const Entry kTable[] = {
    /* The rate gyros (cal_matrix in rad/s per reading unit, readings in deg/s by default). */
    SENSOR("CAL_GYRO_", gyro, "deg/s", "V/(deg/s)"),
    /* The accelerometers (readings and rates in m/s^2). */
    SENSOR("CAL_ACC_", acc, "m/s^2", "V/(m/s^2)"),
    /* Board level: the sensor board's roll and pitch on the airframe (PREFLIGHT_CALIBRATION param5 = 2). */
    VF("CAL_LEVEL_ROLL", level_rad[0], "rad", -QZ_LEVEL_MAX_RAD, QZ_LEVEL_MAX_RAD),
    VF("CAL_LEVEL_PITCH", level_rad[1], "rad", -QZ_LEVEL_MAX_RAD, QZ_LEVEL_MAX_RAD),
    /* ESC PWM (Table 2's per-motor limits). */
    VI("ESC_PROTOCOL", esc.protocol, CT_ENUM, 0.0f, 2.0f),
    VF("ESC_RATE", esc.rate_hz, "Hz", QZ_ESC_RATE_MIN_HZ, QZ_ESC_RATE_MAX_HZ),
    /* 0: one frame per tick; otherwise at least QZ_ESC_ONESHOT_RATE_MIN_HZ (qz_esc_check_settings). */
    VF("ESC_OS_RATE", esc.oneshot_rate_hz, "Hz", 0.0f, QZ_ESC_ONESHOT_RATE_MAX_HZ),
    VF("ESC_STOP_DUTY", esc.stop_duty_pct, "%", QZ_ESC_DUTY_MIN_PCT, QZ_ESC_DUTY_MAX_PCT),
    VF("ESC_MIN_DUTY1", esc.min_duty_pct[0], "%", QZ_ESC_DUTY_MIN_PCT, QZ_ESC_DUTY_MAX_PCT),
    VF("ESC_MIN_DUTY2", esc.min_duty_pct[1], "%", QZ_ESC_DUTY_MIN_PCT, QZ_ESC_DUTY_MAX_PCT),
    VF("ESC_MIN_DUTY3", esc.min_duty_pct[2], "%", QZ_ESC_DUTY_MIN_PCT, QZ_ESC_DUTY_MAX_PCT),
    VF("ESC_MIN_DUTY4", esc.min_duty_pct[3], "%", QZ_ESC_DUTY_MIN_PCT, QZ_ESC_DUTY_MAX_PCT),
    VF("ESC_MAX_DUTY1", esc.max_duty_pct[0], "%", QZ_ESC_DUTY_MIN_PCT, QZ_ESC_DUTY_MAX_PCT),
    VF("ESC_MAX_DUTY2", esc.max_duty_pct[1], "%", QZ_ESC_DUTY_MIN_PCT, QZ_ESC_DUTY_MAX_PCT),
    VF("ESC_MAX_DUTY3", esc.max_duty_pct[2], "%", QZ_ESC_DUTY_MIN_PCT, QZ_ESC_DUTY_MAX_PCT),
    VF("ESC_MAX_DUTY4", esc.max_duty_pct[3], "%", QZ_ESC_DUTY_MIN_PCT, QZ_ESC_DUTY_MAX_PCT),
    /* The estimator (qz_ahrs) and the paper's integrator. */
    VI("EST_TYPE", estimator, CT_ENUM, 0.0f, 1.0f),
    VF("EST_TAU_ACC", ahrs.tau_acc_s, "s", QZ_AHRS_TAU_ACC_MIN_S, QZ_AHRS_TAU_ACC_MAX_S),
    VF("EST_TAU_RATE", ahrs.tau_rate_ref_rad_s, "rad/s", 0.0f, QZ_AHRS_TAU_RATE_MAX_RAD_S),
    VF("EST_BIAS_TAU_R", ahrs.bias_tau_rest_s, "s", QZ_AHRS_BIAS_TAU_REST_MIN_S, QZ_AHRS_BIAS_TAU_REST_MAX_S),
    VF("EST_BIAS_TAU_M", ahrs.bias_tau_motion_s, "s", 0.0f, QZ_AHRS_BIAS_TAU_MOTION_MAX_S),
    VF("EST_BIAS_MAX", ahrs.bias_max_rad_s, "rad/s", 0.0f, QZ_AHRS_BIAS_LIMIT_MAX_RAD_S),
    VF("EST_REST_GYR", ahrs.rest_gyr_rad_s, "rad/s", QZ_AHRS_REST_GYR_MIN_RAD_S, QZ_AHRS_REST_GYR_MAX_RAD_S),
    VF("EST_REST_ACC", ahrs.rest_acc_mps2, "m/s^2", QZ_AHRS_REST_ACC_MIN_MPS2, QZ_AHRS_REST_ACC_MAX_MPS2),
    VF("EST_REST_TIME", ahrs.rest_time_s, "s", 0.0f, QZ_AHRS_REST_TIME_MAX_S),
    VF("EST_REST_TAU", ahrs.rest_filter_tau_s, "s", QZ_AHRS_REST_TAU_MIN_S, QZ_AHRS_REST_TAU_MAX_S),
    VF("EST_ACC_RANGE", ahrs.acc_range_mps2, "m/s^2", QZ_AHRS_ACC_RANGE_MIN_MPS2, QZ_AHRS_ACC_RANGE_MAX_MPS2),
    VF("EST_GYR_RANGE", ahrs.gyro_range_rad_s, "rad/s", QZ_AHRS_GYRO_RANGE_MIN_RAD_S, QZ_AHRS_GYRO_RANGE_MAX_RAD_S),
    VF("EST_GRAVITY", ahrs.gravity_mps2, "m/s^2", QZ_AHRS_GRAVITY_MIN_MPS2, QZ_AHRS_GRAVITY_MAX_MPS2),
    VF("EST_LATENCY", ahrs.latency_s, "s", 0.0f, QZ_AHRS_LATENCY_MAX_S),
    VF("EST_RK4_STEP", attitude.step_s, "s", QZ_RK4_STEP_MIN_S, QZ_RK4_STEP_MAX_S),
    VI("EST_RK4_RATES", attitude.rates, CT_ENUM, 0.0f, 1.0f),
    VF("EST_RK4_MAX_DT", attitude.max_dt_s, "s", QZ_RK4_MAX_DT_MIN_S, QZ_RK4_MAX_DT_MAX_S),
    VF("IMU_RATE", imu_rate_hz, "Hz", QZ_VEHICLE_RATE_MIN_HZ, QZ_VEHICLE_RATE_MAX_HZ),
    VI("EST_RATE_DIV", ahrs_divider, CT_UINT, (float)QZ_VEHICLE_DIVIDER_MIN, (float)QZ_VEHICLE_DIVIDER_MAX),
    VI("CTL_RATE_DIV", control_divider, CT_UINT, (float)QZ_VEHICLE_DIVIDER_MIN, (float)QZ_VEHICLE_DIVIDER_MAX),
    /* The mixer ("+" or "X", arm, kM/kF, full thrust per rotor, air mode). */
    VI("MIX_FRAME", mixer.frame, CT_ENUM, 0.0f, 1.0f),
    VF("MIX_ARM_LEN", mixer.arm_length_m, "m", QZ_MIX_ARM_MIN_M, QZ_MIX_ARM_MAX_M),
    VF("MIX_YAW_K", mixer.torque_to_thrust_m, "m", QZ_MIX_YAW_K_MIN_M, QZ_MIX_YAW_K_MAX_M),
    VF("MIX_MAX_THRUST", mixer.max_thrust_n, "N", QZ_MIX_THRUST_MIN_N, QZ_MIX_THRUST_MAX_N),
    VI("MIX_AIRMODE", mixer.allow_collective_raise, CT_BOOL, 0.0f, 1.0f),
    /* The supervisor (qz_supervisor): arming checks, failsafes and their actions, motor-test caps. */
    VI("ARM_CHECKS", supervisor.arm_checks, CT_UINT, 0.0f, 255.0f),
    VF("ARM_MAX_THR", supervisor.arm_max_throttle, "", 0.0f, 1.0f),
    VF("ARM_MAX_TILT", supervisor.arm_max_tilt_rad, "rad", QZ_SUP_TILT_MIN_RAD, QZ_SUP_TILT_MAX_RAD),
    VF("ARM_MIN_BAT_V", supervisor.arm_min_battery_v, "V", 0.0f, QZ_SUP_BATTERY_MAX_V),
    VF("FS_MAX_TILT", supervisor.fs_max_tilt_rad, "rad", QZ_SUP_TILT_MIN_RAD, QZ_SUP_TILT_MAX_RAD),
    VF("FS_MIN_BAT_V", supervisor.fs_min_battery_v, "V", 0.0f, QZ_SUP_BATTERY_MAX_V),
    VF("FS_GYRO_S", supervisor.gyro_fault_s, "s", 0.0f, QZ_SUP_GYRO_FAULT_MAX_S),
    VF("FS_BAT_S", supervisor.battery_fault_s, "s", 0.0f, QZ_SUP_BATTERY_FAULT_MAX_S),
    VI("FS_LINK_ACTION", supervisor.action[0], CT_UINT, 0.0f, 2.0f),
    VI("FS_GYRO_ACTION", supervisor.action[1], CT_UINT, 0.0f, 2.0f),
    VI("FS_EST_ACTION", supervisor.action[2], CT_UINT, 0.0f, 2.0f),
    VI("FS_TILT_ACTION", supervisor.action[3], CT_UINT, 0.0f, 2.0f),
    VI("FS_BAT_ACTION", supervisor.action[4], CT_UINT, 0.0f, 2.0f),
    VI("FS_CMD_ACTION", supervisor.action[5], CT_UINT, 0.0f, 2.0f),
    VF("MOT_TEST_MAX_THR", supervisor.motor_test_max_throttle, "", 0.0f, 1.0f),
    VF("MOT_TEST_MAX_S", supervisor.motor_test_max_s, "s", QZ_SUP_MOTOR_TEST_MIN_S, QZ_SUP_MOTOR_TEST_MAX_S),
    /* The attitude and rate controller (qz_control, docs/control.md), roll/pitch/yaw. */
    /* Roll and pitch need feedback (QZ_CTL_FEEDBACK_MIN), yaw may be left without. */
    VF("CTL_ATT_P_R", control.att_p[0], "1/s", QZ_CTL_FEEDBACK_MIN, QZ_CTL_ATT_P_MAX),
    VF("CTL_ATT_P_P", control.att_p[1], "1/s", QZ_CTL_FEEDBACK_MIN, QZ_CTL_ATT_P_MAX),
    VF("CTL_ATT_P_Y", control.att_p[2], "1/s", 0.0f, QZ_CTL_ATT_P_MAX),
    CTL3("CTL_RATE_MAX_", control.rate_max_rad_s, "rad/s", QZ_CTL_RATE_LIMIT_MIN_RAD_S, QZ_CTL_RATE_LIMIT_MAX_RAD_S),
    VF("CTL_RATE_P_R", control.rate_p[0], "N*m/(rad/s)", QZ_CTL_FEEDBACK_MIN, QZ_CTL_RATE_P_MAX),
    VF("CTL_RATE_P_P", control.rate_p[1], "N*m/(rad/s)", QZ_CTL_FEEDBACK_MIN, QZ_CTL_RATE_P_MAX),
    VF("CTL_RATE_P_Y", control.rate_p[2], "N*m/(rad/s)", 0.0f, QZ_CTL_RATE_P_MAX),
    CTL3("CTL_RATE_I_", control.rate_i, "N*m/rad", 0.0f, QZ_CTL_RATE_I_MAX),
    CTL3("CTL_RATE_D_", control.rate_d, "N*m/(rad/s^2)", 0.0f, QZ_CTL_RATE_D_MAX),
    CTL3("CTL_RATE_FF_", control.rate_ff, "N*m/(rad/s)", 0.0f, QZ_CTL_RATE_FF_MAX),
    CTL3("CTL_I_MAX_", control.i_max_nm, "N*m", 0.0f, QZ_CTL_I_LIMIT_MAX_NM),
    VF("CTL_D_CUTOFF", control.d_cutoff_hz, "Hz", QZ_CTL_D_CUTOFF_MIN_HZ, QZ_CTL_D_CUTOFF_MAX_HZ),
    VF("CTL_MAX_TILT", control.max_tilt_rad, "rad", QZ_CTL_TILT_MIN_RAD, QZ_CTL_TILT_MAX_RAD),
    VF("CTL_YAW_RATE", control.stab_yaw_rate_rad_s, "rad/s", QZ_CTL_RATE_LIMIT_MIN_RAD_S, QZ_CTL_RATE_LIMIT_MAX_RAD_S),
    CTL3("CTL_ACRO_", control.acro_rate_rad_s, "rad/s", QZ_CTL_RATE_LIMIT_MIN_RAD_S, QZ_CTL_RATE_LIMIT_MAX_RAD_S),
    VF("MOT_THR_FAC", control.thrust_model_factor, "", 0.0f, 1.0f),
    VF("BAT_V_REF", battery_ref_v, "V", 0.0f, QZ_VEHICLE_BATTERY_REF_MAX_V),
    /* Link-loss failsafe, motor test caps, telemetry rates. */
    LF("FS_LINK_TIMEOUT", failsafe_timeout_s, "s", QZ_LINK_TIMEOUT_MIN_S, QZ_LINK_TIMEOUT_MAX_S),
    LF("FS_CMD_TIMEOUT", command_timeout_s, "s", QZ_LINK_TIMEOUT_MIN_S, QZ_LINK_TIMEOUT_MAX_S),
    LF("SR_HEARTBEAT", rate_hz[0], "Hz", QZ_LINK_HEARTBEAT_MIN_HZ, QZ_LINK_HEARTBEAT_MAX_HZ),
    LF("SR_SYS_STATUS", rate_hz[1], "Hz", 0.0f, QZ_LINK_STREAM_MAX_HZ),
    LF("SR_ATTITUDE", rate_hz[2], "Hz", 0.0f, QZ_LINK_STREAM_MAX_HZ),
    LF("SR_ATTITUDE_Q", rate_hz[3], "Hz", 0.0f, QZ_LINK_STREAM_MAX_HZ),
    LF("SR_SCALED_IMU", rate_hz[4], "Hz", 0.0f, QZ_LINK_STREAM_MAX_HZ),
    LF("SR_RAW_IMU", rate_hz[5], "Hz", 0.0f, QZ_LINK_STREAM_MAX_HZ),
    LF("SR_SERVO_OUT", rate_hz[6], "Hz", 0.0f, QZ_LINK_STREAM_MAX_HZ),
    LF("SR_BATTERY", rate_hz[7], "Hz", 0.0f, QZ_LINK_STREAM_MAX_HZ),
};

enum { kCount = sizeof kTable / sizeof kTable[0] };
/* The SR_* rows index rate_hz with literals (their paths are the JSON keys); keep them in step. */
_Static_assert(QZ_STREAM_HEARTBEAT == 0 && QZ_STREAM_SYS_STATUS == 1 && QZ_STREAM_ATTITUDE == 2 &&
                   QZ_STREAM_ATTITUDE_QUATERNION == 3 && QZ_STREAM_SCALED_IMU == 4 &&
                   QZ_STREAM_RAW_IMU == 5 && QZ_STREAM_SERVO_OUTPUT_RAW == 6 &&
                   QZ_STREAM_BATTERY_STATUS == 7 && QZ_STREAM_COUNT == 8,
               "the SR_* parameter rows no longer match QzTelemetryStream");
_Static_assert(kCount <= QZ_PARAMS_MAX, "the parameter table outgrew QZ_PARAMS_MAX");
_Static_assert(QZ_STREAM_COUNT <= sizeof(((QzLinkSettings *)0)->rate_hz) / sizeof(float),
               "QzLinkSettings.rate_hz has no room for every telemetry stream");

QzLinkSettings qz_link_default_settings(void)
{
    QzLinkSettings s;
    memset(&s, 0, sizeof s);
    /* The ground station's heartbeat comes at 1 Hz (QGroundControl, MAVProxy, MAVSDK): three missed
     * ones are a lost station; the pilot's stream (MANUAL_CONTROL, >= 10 Hz while flying on it) keeps
     * the paper's fast stop, like PX4's RC loss against its data-link loss (docs/safety.md). */
    s.failsafe_timeout_s = 3.0f;
    s.command_timeout_s = 0.5f;
    s.rate_hz[QZ_STREAM_HEARTBEAT] = 1.0f;
    s.rate_hz[QZ_STREAM_SYS_STATUS] = 1.0f;
    s.rate_hz[QZ_STREAM_ATTITUDE] = 10.0f;
    s.rate_hz[QZ_STREAM_ATTITUDE_QUATERNION] = 5.0f;
    s.rate_hz[QZ_STREAM_SCALED_IMU] = 5.0f;
    s.rate_hz[QZ_STREAM_RAW_IMU] = 2.0f;
    s.rate_hz[QZ_STREAM_SERVO_OUTPUT_RAW] = 5.0f;
    s.rate_hz[QZ_STREAM_BATTERY_STATUS] = 1.0f;
    return s;
}

static bool in_range(float x, float lo, float hi) { return x >= lo && x <= hi; } /* false for NaN */

QzStatus qz_link_check_settings(const QzLinkSettings *s)
{
    if (s == NULL || !in_range(s->failsafe_timeout_s, QZ_LINK_TIMEOUT_MIN_S, QZ_LINK_TIMEOUT_MAX_S) ||
        !in_range(s->command_timeout_s, QZ_LINK_TIMEOUT_MIN_S, QZ_LINK_TIMEOUT_MAX_S) ||
        !in_range(s->rate_hz[QZ_STREAM_HEARTBEAT], QZ_LINK_HEARTBEAT_MIN_HZ, QZ_LINK_HEARTBEAT_MAX_HZ)) {
        return QZ_ERR_ARG;
    }
    for (int i = 0; i < QZ_STREAM_COUNT; i++) {
        if (i != QZ_STREAM_HEARTBEAT && !in_range(s->rate_hz[i], 0.0f, QZ_LINK_STREAM_MAX_HZ)) {
            return QZ_ERR_ARG;
        }
    }
    return QZ_OK;
}

size_t qz_params_count(void) { return kCount; }

static void *field(const Entry *e, QzVehicleSettings *v, QzLinkSettings *l)
{
    return e->target == TO_LINK ? (void *)((uint8_t *)l + e->offset) : (void *)((uint8_t *)v + e->offset);
}

/* Unsigned fields of 1, 2 or 4 bytes, through memcpy: enums have the platform's size. */
static uint32_t read_uint(const void *p, uint8_t size)
{
    uint8_t u8;
    uint16_t u16;
    uint32_t u32;
    switch (size) {
    case 1: memcpy(&u8, p, 1); return u8;
    case 2: memcpy(&u16, p, 2); return u16;
    default: memcpy(&u32, p, 4); return u32;
    }
}

static void write_uint(void *p, uint8_t size, uint32_t value)
{
    uint8_t u8 = (uint8_t)value;
    uint16_t u16 = (uint16_t)value;
    switch (size) {
    case 1: memcpy(p, &u8, 1); break;
    case 2: memcpy(p, &u16, 2); break;
    default: memcpy(p, &value, 4); break;
    }
}

static float read_value(const Entry *e, QzVehicleSettings *v, QzLinkSettings *l)
{
    const void *p = field(e, v, l);
    if (e->ctype == CT_FLOAT) {
        float f;
        memcpy(&f, p, sizeof f);
        return f;
    }
    if (e->ctype == CT_BOOL) {
        bool b;
        memcpy(&b, p, sizeof b);
        return b ? 1.0f : 0.0f;
    }
    return (float)read_uint(p, e->size);
}

QzStatus qz_params_describe(size_t index, QzParamInfo *info)
{
    if (index >= kCount || info == NULL) {
        return QZ_ERR_ARG;
    }
    const Entry *e = &kTable[index];
    info->name = e->name;
    info->path = e->path;
    info->unit = e->unit;
    info->type = e->ctype == CT_FLOAT ? QZ_PARAM_FLOAT : QZ_PARAM_INT32;
    info->min_value = e->min_value;
    info->max_value = e->max_value;
    info->default_value = NAN;
    return QZ_OK;
}

QzStatus qz_params_info(size_t index, QzParamInfo *info)
{
    if (qz_params_describe(index, info) != QZ_OK) {
        return QZ_ERR_ARG;
    }
    QzVehicleSettings v = qz_vehicle_default_settings();
    QzLinkSettings l = qz_link_default_settings();
    info->default_value = read_value(&kTable[index], &v, &l);
    return QZ_OK;
}

int qz_params_find(const char *name)
{
    if (name == NULL) {
        return -1;
    }
    for (size_t i = 0; i < kCount; i++) {
        if (strncmp(kTable[i].name, name, QZ_PARAM_NAME_LEN) == 0) {
            return (int)i;
        }
    }
    return -1;
}

void qz_params_defaults(QzParams *params)
{
    QzVehicleSettings v = qz_vehicle_default_settings();
    QzLinkSettings l = qz_link_default_settings();
    memset(params, 0, sizeof *params);
    for (size_t i = 0; i < kCount; i++) {
        params->value[i] = read_value(&kTable[i], &v, &l);
    }
}

QzStatus qz_params_set(QzParams *params, size_t index, float value)
{
    if (params == NULL || index >= kCount || !isfinite(value) || value < kTable[index].min_value ||
        value > kTable[index].max_value) {
        return QZ_ERR_ARG;
    }
    /* Integers are held exactly in a float below 2^24, and every integer range here is below it. */
    if (kTable[index].ctype != CT_FLOAT && value != (float)(int32_t)value) {
        return QZ_ERR_ARG;
    }
    params->value[index] = value;
    return QZ_OK;
}

/* The vehicle's own init checks every module's settings together (cross-field limits such as
 * ESC min < max); the link settings only have per-parameter ranges, checked again as a whole by
 * qz_link_check_settings, the link's own check. */
QzStatus qz_params_apply(const QzParams *params, QzVehicleSettings *vehicle, QzLinkSettings *link)
{
    if (params == NULL || vehicle == NULL || link == NULL) {
        return QZ_ERR_ARG;
    }
    QzVehicleSettings v = qz_vehicle_default_settings();
    QzLinkSettings l = qz_link_default_settings();
    for (size_t i = 0; i < kCount; i++) {
        const Entry *e = &kTable[i];
        float x = params->value[i];
        if (!(x >= e->min_value && x <= e->max_value)) {
            return QZ_ERR_ARG;
        }
        void *p = field(e, &v, &l);
        if (e->ctype == CT_FLOAT) {
            memcpy(p, &x, sizeof x);
        } else if (e->ctype == CT_BOOL) {
            bool b = x != 0.0f;
            memcpy(p, &b, sizeof b);
        } else {
            write_uint(p, e->size, (uint32_t)x);
        }
    }
    QzVehicle probe;
    if (qz_link_check_settings(&l) != QZ_OK || qz_vehicle_init(&probe, &v) != QZ_OK) {
        return QZ_ERR_ARG;
    }
    *vehicle = v;
    *link = l;
    return QZ_OK;
}
