/*
 * What flows between the stages of one vehicle tick, in data-flow order (qz_step, qz_vehicle.h):
 *
 *   QzVehicleInputs (ADC counts, time, the ground's commands)
 *     -> qz_imu_update      -> QzImuSample     calibrated rates and specific force, board levelled
 *     -> qz_estimate_update -> QzEstimate      attitude, gyro bias, rest and convergence
 *     -> qz_setpoint_update -> QzSetpoint      the ground's demand, checked
 *     -> qz_safety_update   -> QzDecision      the supervisor's: armed, motor test, failsafe
 *     -> qz_flight_update   -> QzControlOutput the mode flown, its rate set-point, torque, collective
 *     -> qz_motors_update   -> QzMotorCommand  per-motor throttle and which ESCs may run
 *     -> qz_esc_output_motors -> QzEscOutput   pulses
 *
 * Each stage reads only the structs before it (and its own state); none writes another's. Every
 * struct carries the QzVehicleFlags its stage raised, which the tick ORs into its outputs.
 */
#ifndef QZ_STAGES_H
#define QZ_STAGES_H

#include <stdbool.h>
#include <stdint.h>
#include "qz_vehicle_settings.h"

typedef struct {
    uint64_t time_us;             /* time of this gyro sample, microseconds, strictly increasing
                                     (integer: a float in seconds loses millisecond resolution
                                     after a few hours) */
    uint16_t gyro_counts[3];      /* raw ADC counts, x y z */
    uint16_t acc_counts[3];       /* raw accelerometer ADC counts, x y z */
    bool arm;                     /* ground station: true = motors on, false = off (a rising edge asks
                                     the supervisor to arm, a falling one disarms) */
    bool arm_command;             /* an arm command arrived this tick: a request even if arm was
                                     already true (after a refusal, a new command asks again) */
    float throttle;               /* ground station speed command, [0, 1] to all motors */
    uint8_t mode;                 /* QzFlightMode; an unknown or unavailable mode flies OPEN_LOOP */
    float stick[3];               /* roll, pitch, yaw sticks in [-1, 1] (STABILIZED, RATE) */
    bool kill;                    /* stop the motors now, from any state */
    bool link_ok;                 /* the ground station is present (the node measures it) */
    bool command_lost;            /* the pilot's command stream, flowing while armed, has stopped (the
                                     node measures it; false where there is none, as in a scenario) */
    float battery_v;              /* pack voltage, V; not finite or <= 0: unknown */
    bool gyro_calibrated;         /* a gyro bias calibration was done (PREFLIGHT_CALIBRATION) */
    bool motor_test;              /* start a motor test this tick (disarmed only) ... */
    int8_t motor_test_motor;      /* ... of motor 0..3 ... */
    float motor_test_throttle;    /* ... at this throttle (capped by the supervisor) ... */
    float motor_test_s;           /* ... for this long (capped); throttle 0 or a disarm ends it */
} QzVehicleInputs;

typedef struct {
    uint64_t time_us;             /* the sample's time (QzVehicleInputs.time_us) */
    QzGyroSample gyro;            /* calibrated body rate, rad/s in .rate, board levelled */
    QzGyroSample acc;             /* specific force, m/s^2 in .rate, board levelled */
    uint32_t flags;               /* QZ_VEHICLE_GYRO_SATURATED, QZ_VEHICLE_ACC_SATURATED */
} QzImuSample;

typedef struct {
    QzQuat q;                     /* attitude, body-to-NED */
    QzVec3 gyro_bias;             /* the estimator's gyro bias, rad/s (0 for the paper's integrator) */
    bool at_rest;                 /* the estimator's rest detector */
    bool converged;               /* the estimate can be flown on (2 tau_acc of accelerometer fixes) */
    QzStatus status;              /* QZ_ERR_TIME for a sample whose time did not advance or jumped */
    uint32_t flags;               /* QZ_VEHICLE_TIME_REJECTED, _SAMPLE_REJECTED, _ATTITUDE_SINGULAR */
} QzEstimate;

typedef struct {
    float throttle;               /* collective command, [0, 1] (a non-finite one is 0) */
    uint8_t mode;                 /* QzFlightMode asked for */
    float stick[3];               /* roll, pitch, yaw sticks, [-1, 1] */
    uint32_t flags;               /* QZ_VEHICLE_THROTTLE_INVALID */
} QzSetpoint;

typedef struct {
    QzSupervisorOutputs supervisor; /* state, events, refusal and failsafe of this tick */
    bool armed;                   /* the motors may run on the flight controller's command */
    bool gyro_calibrated;         /* as the supervisor saw it */
    int8_t arm_blocker;           /* disarmed: the arming check an arm request would fail now, -1 none
                                     (ready to arm); armed: -1 */
    uint32_t flags;               /* QZ_VEHICLE_GYRO_STUCK, QZ_VEHICLE_ARM_REFUSED */
} QzDecision;

typedef struct {
    uint8_t mode;                 /* QzFlightMode flown (OPEN_LOOP disarmed, or when the asked one cannot fly) */
    QzVec3 rate_sp;               /* body-rate set-point, rad/s (closed-loop modes; 0 otherwise) */
    QzVec3 torque_nm;             /* torque demand, N*m */
    float collective_n;           /* thrust demand, N */
    uint32_t flags;               /* QZ_VEHICLE_MODE_REFUSED */
} QzControlOutput;

typedef struct {
    QzMixerOutput mix;            /* per-motor thrust */
    float throttle[QZ_MOTOR_COUNT]; /* throttle for each ESC, [0, 1] */
    bool run[QZ_MOTOR_COUNT];     /* which ESCs get a running pulse (the rest the stop pulse): all when
                                     armed, the tested one in a motor test, none otherwise */
    uint8_t saturation;           /* QZ_CONTROL_SAT_* of this mix, the controller's anti-windup next tick */
    uint32_t flags;               /* QZ_VEHICLE_MIXER_LIMITED */
} QzMotorCommand;

#endif
