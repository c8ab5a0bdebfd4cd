/*
 * The safety supervisor: whether the motors may run, and what stops them.
 *
 * Two tables (qz_supervisor.c) hold the rules, one row each, so a rule is
 * added, read and tested in one place:
 *  - arming checks, all of which must pass for an arm request to be granted;
 *    the first that fails is named in the refusal (COMMAND_ACK, STATUSTEXT);
 *  - failsafes, checked on every armed tick, each with its action.
 * A kill stops the motors at once from any state. The motor test runs only
 * while disarmed, for a bounded time, at a capped throttle.
 *
 * The supervisor reads facts (QzSupervisorFacts) that the vehicle tick and the
 * link gather; it never looks at sensors itself, so every transition is a pure
 * function of its inputs and unit-tested as such.
 */
#ifndef QZ_SUPERVISOR_H
#define QZ_SUPERVISOR_H

#include <stdbool.h>
#include <stdint.h>
#include "qz_status.h"
#include "qz_units.h"

typedef enum {
    QZ_SUP_DISARMED = 0,
    QZ_SUP_ARMED = 1,
    QZ_SUP_MOTOR_TEST = 2       /* disarmed, one motor driven by the bench test */
} QzSupervisorState;

/* Arming checks, in the order they are evaluated (bits of QzSupervisorSettings.arm_checks). */
typedef enum {
    QZ_CHECK_NOT_MOTOR_TEST = 0,  /* no motor test running */
    QZ_CHECK_LINK = 1,            /* ground link present */
    QZ_CHECK_THROTTLE_LOW = 2,    /* collective command at or below arm_max_throttle */
    QZ_CHECK_GYRO_CALIBRATED = 3, /* a gyro bias calibration since boot (rest or PREFLIGHT_CALIBRATION) */
    QZ_CHECK_GYRO_HEALTHY = 4,    /* gyro finite, not saturated, not stuck */
    QZ_CHECK_ESTIMATOR = 5,       /* attitude estimate converged */
    QZ_CHECK_TILT = 6,            /* tilt below arm_max_tilt_rad */
    QZ_CHECK_BATTERY = 7,         /* battery above arm_min_battery_v (unknown voltage passes) */
    QZ_CHECK_COUNT = 8
} QzArmCheck;

/* Failsafes, checked while armed (bits of QzSupervisorSettings.failsafes). */
typedef enum {
    QZ_FS_LINK = 0,               /* no ground link for the link timeout (the node measures it) */
    QZ_FS_GYRO = 1,               /* gyro NaN, saturated or stuck for gyro_fault_s */
    QZ_FS_ESTIMATOR = 2,          /* the estimate is not finite */
    QZ_FS_TILT = 3,               /* tilt beyond fs_max_tilt_rad */
    QZ_FS_BATTERY = 4,            /* battery below fs_min_battery_v for battery_fault_s */
    QZ_FS_COMMAND = 5,            /* the pilot's command stream (MANUAL_CONTROL) stopped while flying
                                     on it (the node measures it) */
    QZ_FS_COUNT = 6
} QzFailsafe;

typedef enum {
    QZ_SUP_ACTION_DISARM = 0,      /* motors to the stop pulse (the test-stand default) */
    QZ_SUP_ACTION_HOLD = 1,        /* keep flying on the last command (report only) */
    QZ_SUP_ACTION_NONE = 2         /* the rule is off */
} QzSupervisorAction;

/* The range of each setting, declared once: qz_supervisor_init checks against these, and the
 * parameter table (qz_params.c) offers the same bounds to the ground station. Throttles are in
 * [0, 1], actions QzSupervisorAction. */
#define QZ_SUP_TILT_MIN_RAD 1e-3f
#define QZ_SUP_TILT_MAX_RAD QZ_PI
#define QZ_SUP_BATTERY_MAX_V 100.0f
#define QZ_SUP_GYRO_FAULT_MAX_S 60.0f
#define QZ_SUP_BATTERY_FAULT_MAX_S 600.0f
#define QZ_SUP_MOTOR_TEST_MIN_S 0.1f
#define QZ_SUP_MOTOR_TEST_MAX_S 60.0f

typedef struct {
    uint32_t arm_checks;          /* bit per QzArmCheck that is enforced; all by default */
    float arm_max_throttle;       /* [0, 1] */
    float arm_max_tilt_rad;       /* (0, pi] */
    float arm_min_battery_v;      /* V; 0: off */
    float fs_max_tilt_rad;        /* (0, pi] */
    float fs_min_battery_v;       /* V; 0: off */
    float gyro_fault_s;           /* a gyro fault must last this long, s */
    float battery_fault_s;        /* a low battery must last this long (sag under load is brief), s */
    uint8_t action[QZ_FS_COUNT];  /* QzSupervisorAction per failsafe */
    float motor_test_max_throttle;/* [0, 1] */
    float motor_test_max_s;       /* longest motor test, s */
} QzSupervisorSettings;

/* What the vehicle tick and the link know about this tick. */
typedef struct {
    float dt_s;                   /* time since the previous supervisor step, s (>= 0) */
    bool link_ok;                 /* the ground station is there (heartbeats) */
    bool command_lost;            /* the pilot's command stream, flowing while armed, has stopped */
    float throttle;               /* the collective command, [0, 1] */
    bool gyro_calibrated;
    bool gyro_fault;              /* this sample: NaN, saturated or stuck */
    bool estimator_converged;
    bool estimate_finite;
    float cos_tilt;               /* cosine of the angle between body z and the vertical (R33 of the
                                     body-to-NED rotation: no trigonometry per tick) */
    float battery_v;              /* not finite or <= 0: unknown */
} QzSupervisorFacts;

/* Requests from the ground (or the script); each is acted on in the tick it arrives. */
typedef struct {
    bool arm;                     /* an arm request arrived this step (the caller passes edges) */
    bool disarm;
    bool kill;                    /* stop the motors now, from any state */
    bool motor_test;              /* start a test: motor, throttle, seconds below (throttle 0 or no
                                     time stops a running test) */
    int8_t motor_test_motor;      /* 0..3 */
    float motor_test_throttle;
    float motor_test_s;
} QzSupervisorRequests;

typedef enum {
    QZ_SUP_EVENT_ARMED = 1,
    QZ_SUP_EVENT_DISARMED = 2,
    QZ_SUP_EVENT_ARM_REFUSED = 4,
    QZ_SUP_EVENT_FAILSAFE = 8,
    QZ_SUP_EVENT_KILLED = 16,
    QZ_SUP_EVENT_MOTOR_TEST_STARTED = 32,
    QZ_SUP_EVENT_MOTOR_TEST_ENDED = 64,
    QZ_SUP_EVENT_MOTOR_TEST_REFUSED = 128
} QzSupervisorEvent;

typedef struct {
    QzSupervisorState state;
    uint32_t events;              /* QzSupervisorEvent bits of this step */
    int8_t refused_check;         /* QzArmCheck that refused an arm this step, -1: none */
    int8_t failsafe;              /* QzFailsafe that acted this step, -1: none */
    int8_t motor_test_motor;      /* while MOTOR_TEST: the motor and its capped throttle */
    float motor_test_throttle;
} QzSupervisorOutputs;

typedef struct {
    QzSupervisorSettings settings;
    float arm_cos_tilt, fs_cos_tilt; /* cosines of the tilt limits, derived at init */
    QzSupervisorState state;
    float gyro_fault_for_s;       /* how long the gyro fault has lasted */
    float battery_low_for_s;
    float motor_test_left_s;
    int8_t motor_test_motor;
    float motor_test_throttle;
    uint32_t failsafes_active;    /* bits of failsafes already reported (each acts once per episode) */
} QzSupervisor;

QzSupervisorSettings qz_supervisor_default_settings(void);

/* QZ_ERR_ARG (supervisor untouched) for out-of-range settings. Starts disarmed. */
QzStatus qz_supervisor_init(QzSupervisor *sup, const QzSupervisorSettings *settings);

/* One step: kill, then disarm, motor test, arming, failsafes, in that order of precedence. */
void qz_supervisor_step(QzSupervisor *sup, const QzSupervisorFacts *facts, const QzSupervisorRequests *req,
                        QzSupervisorOutputs *out);

/* The first enforced arming check that fails on these facts (a QzArmCheck), or -1 when an arm
 * request would be granted now: the pre-arm state ground stations show (SYS_STATUS). */
int qz_supervisor_arm_blocker(const QzSupervisor *sup, const QzSupervisorFacts *facts);

/* Short names for refusals and events ("ground link", "throttle not low", ...); "" out of range. */
const char *qz_arm_check_name(int check);
const char *qz_failsafe_name(int failsafe);

#endif
