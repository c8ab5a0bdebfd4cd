/* The safety supervisor (see qz_supervisor.h): two rule tables and the state machine around them. */
#include "quetzal/qz_supervisor.h"
#include "quetzal/qz_units.h"

#include <math.h>
#include <stddef.h>


typedef bool (*CheckFn)(const QzSupervisor *sup, const QzSupervisorFacts *f);

typedef struct {
    QzArmCheck id;
    const char *name;             /* completes "Arm refused: ..." */
    CheckFn pass;
} ArmRule;

static bool not_motor_test(const QzSupervisor *sup, const QzSupervisorFacts *f)
{
    (void)f;
    return sup->state != QZ_SUP_MOTOR_TEST;
}
static bool link(const QzSupervisor *sup, const QzSupervisorFacts *f)
{
    (void)sup;
    return f->link_ok;
}
static bool throttle_low(const QzSupervisor *sup, const QzSupervisorFacts *f)
{
    return f->throttle <= sup->settings.arm_max_throttle; /* false for NaN */
}
static bool gyro_calibrated(const QzSupervisor *sup, const QzSupervisorFacts *f)
{
    (void)sup;
    return f->gyro_calibrated;
}
static bool gyro_healthy(const QzSupervisor *sup, const QzSupervisorFacts *f)
{
    (void)sup;
    return !f->gyro_fault;
}
static bool estimator(const QzSupervisor *sup, const QzSupervisorFacts *f)
{
    (void)sup;
    return f->estimator_converged && f->estimate_finite;
}
static bool tilt(const QzSupervisor *sup, const QzSupervisorFacts *f)
{
    return f->cos_tilt >= sup->arm_cos_tilt; /* false for NaN */
}
static bool battery_known_low(float v, float limit)
{
    return limit > 0.0f && isfinite(v) && v > 0.0f && v < limit;
}
static bool battery(const QzSupervisor *sup, const QzSupervisorFacts *f)
{
    return !battery_known_low(f->battery_v, sup->settings.arm_min_battery_v);
}

static const ArmRule ARM_RULES[QZ_CHECK_COUNT] = {
    {QZ_CHECK_NOT_MOTOR_TEST, "motor test running", not_motor_test},
    {QZ_CHECK_LINK, "no GCS heartbeat or MANUAL_CONTROL", link},
    {QZ_CHECK_THROTTLE_LOW, "throttle not low", throttle_low},
    {QZ_CHECK_GYRO_CALIBRATED, "gyro not calibrated", gyro_calibrated},
    {QZ_CHECK_GYRO_HEALTHY, "gyro fault", gyro_healthy},
    {QZ_CHECK_ESTIMATOR, "attitude not converged", estimator},
    {QZ_CHECK_TILT, "tilted", tilt},
    {QZ_CHECK_BATTERY, "battery low", battery},
};

/* A failsafe's condition; `held` integrates how long a condition that must persist has held. */
typedef bool (*FaultFn)(QzSupervisor *sup, const QzSupervisorFacts *f);

typedef struct {
    QzFailsafe id;
    const char *name;
    FaultFn fault;
} FailsafeRule;

static bool fs_link(QzSupervisor *sup, const QzSupervisorFacts *f)
{
    (void)sup;
    return !f->link_ok;
}
static bool fs_command(QzSupervisor *sup, const QzSupervisorFacts *f)
{
    (void)sup;
    return f->command_lost;
}
static bool fs_gyro(QzSupervisor *sup, const QzSupervisorFacts *f)
{
    sup->gyro_fault_for_s = f->gyro_fault ? sup->gyro_fault_for_s + f->dt_s : 0.0f;
    return f->gyro_fault && sup->gyro_fault_for_s >= sup->settings.gyro_fault_s;
}
static bool fs_estimator(QzSupervisor *sup, const QzSupervisorFacts *f)
{
    (void)sup;
    return !f->estimate_finite;
}
static bool fs_tilt(QzSupervisor *sup, const QzSupervisorFacts *f)
{
    return !(f->cos_tilt >= sup->fs_cos_tilt); /* a NaN tilt is a fault too */
}
static bool fs_battery(QzSupervisor *sup, const QzSupervisorFacts *f)
{
    bool low = battery_known_low(f->battery_v, sup->settings.fs_min_battery_v);
    sup->battery_low_for_s = low ? sup->battery_low_for_s + f->dt_s : 0.0f;
    return low && sup->battery_low_for_s >= sup->settings.battery_fault_s;
}

static const FailsafeRule FS_RULES[QZ_FS_COUNT] = {
    {QZ_FS_LINK, "no ground link", fs_link},
    {QZ_FS_GYRO, "gyro fault", fs_gyro},
    {QZ_FS_ESTIMATOR, "attitude estimate invalid", fs_estimator},
    {QZ_FS_TILT, "tilt limit", fs_tilt},
    {QZ_FS_BATTERY, "battery critical", fs_battery},
    {QZ_FS_COMMAND, "pilot commands lost", fs_command},
};

QzSupervisorSettings qz_supervisor_default_settings(void)
{
    QzSupervisorSettings s;
    s.arm_checks = (1u << QZ_CHECK_COUNT) - 1u;
    s.arm_max_throttle = 0.05f;
    s.arm_max_tilt_rad = 20.0f * QZ_PI / 180.0f;
    s.arm_min_battery_v = 10.5f;  /* 3S at 3.5 V per cell */
    s.fs_max_tilt_rad = 60.0f * QZ_PI / 180.0f;
    s.fs_min_battery_v = 9.6f;    /* 3S at 3.2 V per cell */
    s.gyro_fault_s = 0.1f;
    s.battery_fault_s = 2.0f;
    for (int i = 0; i < QZ_FS_COUNT; i++) {
        s.action[i] = QZ_SUP_ACTION_DISARM;
    }
    s.motor_test_max_throttle = 0.2f;
    s.motor_test_max_s = 5.0f;
    return s;
}

static bool in_range(float x, float lo, float hi) { return x >= lo && x <= hi; } /* false for NaN */

QzStatus qz_supervisor_init(QzSupervisor *sup, const QzSupervisorSettings *s)
{
    if (sup == NULL || s == NULL || (s->arm_checks >> QZ_CHECK_COUNT) != 0u ||
        !in_range(s->arm_max_throttle, 0.0f, 1.0f) ||
        !in_range(s->arm_max_tilt_rad, QZ_SUP_TILT_MIN_RAD, QZ_SUP_TILT_MAX_RAD) ||
        !in_range(s->fs_max_tilt_rad, QZ_SUP_TILT_MIN_RAD, QZ_SUP_TILT_MAX_RAD) ||
        !in_range(s->arm_min_battery_v, 0.0f, QZ_SUP_BATTERY_MAX_V) ||
        !in_range(s->fs_min_battery_v, 0.0f, QZ_SUP_BATTERY_MAX_V) ||
        !in_range(s->gyro_fault_s, 0.0f, QZ_SUP_GYRO_FAULT_MAX_S) ||
        !in_range(s->battery_fault_s, 0.0f, QZ_SUP_BATTERY_FAULT_MAX_S) ||
        !in_range(s->motor_test_max_throttle, 0.0f, 1.0f) ||
        !in_range(s->motor_test_max_s, QZ_SUP_MOTOR_TEST_MIN_S, QZ_SUP_MOTOR_TEST_MAX_S)) {
        return QZ_ERR_ARG;
    }
    for (int i = 0; i < QZ_FS_COUNT; i++) {
        if (s->action[i] > QZ_SUP_ACTION_NONE) {
            return QZ_ERR_ARG;
        }
    }
    *sup = (QzSupervisor){0};
    sup->settings = *s;
    sup->arm_cos_tilt = cosf(s->arm_max_tilt_rad);
    sup->fs_cos_tilt = cosf(s->fs_max_tilt_rad);
    sup->state = QZ_SUP_DISARMED;
    sup->motor_test_motor = -1;
    return QZ_OK;
}

static void disarm(QzSupervisor *sup, QzSupervisorOutputs *out)
{
    if (sup->state == QZ_SUP_ARMED) {
        out->events |= QZ_SUP_EVENT_DISARMED;
    } else if (sup->state == QZ_SUP_MOTOR_TEST) {
        out->events |= QZ_SUP_EVENT_MOTOR_TEST_ENDED;
    }
    sup->state = QZ_SUP_DISARMED;
    sup->motor_test_motor = -1;
}

int qz_supervisor_arm_blocker(const QzSupervisor *sup, const QzSupervisorFacts *f)
{
    for (int i = 0; i < QZ_CHECK_COUNT; i++) {
        const ArmRule *r = &ARM_RULES[i];
        if ((sup->settings.arm_checks & (1u << r->id)) != 0u && !r->pass(sup, f)) {
            return (int)r->id;
        }
    }
    return -1;
}

static void try_arm(QzSupervisor *sup, const QzSupervisorFacts *f, QzSupervisorOutputs *out)
{
    int blocker = qz_supervisor_arm_blocker(sup, f);
    if (blocker >= 0) {
        out->events |= QZ_SUP_EVENT_ARM_REFUSED;
        out->refused_check = (int8_t)blocker;
        return;
    }
    sup->state = QZ_SUP_ARMED;
    sup->failsafes_active = 0u;
    out->events |= QZ_SUP_EVENT_ARMED;
}

static void start_motor_test(QzSupervisor *sup, const QzSupervisorRequests *req, QzSupervisorOutputs *out)
{
    const QzSupervisorSettings *s = &sup->settings;
    if (sup->state == QZ_SUP_MOTOR_TEST && !(req->motor_test_throttle > 0.0f && req->motor_test_s > 0.0f)) {
        disarm(sup, out); /* throttle 0 or no time: stop the running test */
        return;
    }
    if (sup->state == QZ_SUP_ARMED || req->motor_test_motor < 0 || req->motor_test_motor > 3 ||
        !isfinite(req->motor_test_throttle) || !(req->motor_test_s > 0.0f)) {
        out->events |= QZ_SUP_EVENT_MOTOR_TEST_REFUSED;
        return;
    }
    float thr = req->motor_test_throttle > 0.0f ? req->motor_test_throttle : 0.0f;
    sup->motor_test_throttle = thr < s->motor_test_max_throttle ? thr : s->motor_test_max_throttle;
    sup->motor_test_left_s = req->motor_test_s < s->motor_test_max_s ? req->motor_test_s : s->motor_test_max_s;
    sup->motor_test_motor = req->motor_test_motor;
    sup->state = QZ_SUP_MOTOR_TEST;
    out->events |= QZ_SUP_EVENT_MOTOR_TEST_STARTED;
}

static void run_failsafes(QzSupervisor *sup, const QzSupervisorFacts *f, QzSupervisorOutputs *out)
{
    for (int i = 0; i < QZ_FS_COUNT; i++) {
        const FailsafeRule *r = &FS_RULES[i];
        uint32_t bit = 1u << r->id;
        bool fault = r->fault(sup, f); /* always evaluated: the persistence timers must run */
        uint8_t action = sup->settings.action[r->id];
        if (!fault) {
            sup->failsafes_active &= ~bit;
            continue;
        }
        if (action == QZ_SUP_ACTION_NONE || (sup->failsafes_active & bit) != 0u || sup->state != QZ_SUP_ARMED) {
            continue;
        }
        sup->failsafes_active |= bit;
        out->events |= QZ_SUP_EVENT_FAILSAFE;
        if (out->failsafe < 0) {
            out->failsafe = (int8_t)r->id;
        }
        if (action == QZ_SUP_ACTION_DISARM) {
            disarm(sup, out);
        }
    }
}

void qz_supervisor_step(QzSupervisor *sup, const QzSupervisorFacts *f, const QzSupervisorRequests *req,
                        QzSupervisorOutputs *out)
{
    out->events = 0u;
    out->refused_check = -1;
    out->failsafe = -1;
    if (req->kill) {
        if (sup->state != QZ_SUP_DISARMED) {
            out->events |= QZ_SUP_EVENT_KILLED;
        }
        disarm(sup, out);
    } else if (req->disarm) {
        disarm(sup, out);
    } else {
        if (sup->state == QZ_SUP_MOTOR_TEST) {
            sup->motor_test_left_s -= f->dt_s > 0.0f ? f->dt_s : 0.0f;
            if (sup->motor_test_left_s <= 0.5f * f->dt_s) { /* to the nearest tick, not by float luck */
                disarm(sup, out);
            }
        }
        if (req->motor_test) {
            start_motor_test(sup, req, out);
        } else if (req->arm && sup->state != QZ_SUP_ARMED) {
            try_arm(sup, f, out);
        }
    }
    run_failsafes(sup, f, out);
    out->state = sup->state;
    out->motor_test_motor = sup->state == QZ_SUP_MOTOR_TEST ? sup->motor_test_motor : -1;
    out->motor_test_throttle = sup->state == QZ_SUP_MOTOR_TEST ? sup->motor_test_throttle : 0.0f;
}

const char *qz_arm_check_name(int check)
{
    return check >= 0 && check < QZ_CHECK_COUNT ? ARM_RULES[check].name : "";
}

const char *qz_failsafe_name(int failsafe)
{
    return failsafe >= 0 && failsafe < QZ_FS_COUNT ? FS_RULES[failsafe].name : "";
}
