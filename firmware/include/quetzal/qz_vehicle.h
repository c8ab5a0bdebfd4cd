/*
 * One vehicle tick: the whole sensor-synchronous pipeline of the paper's
 * flight test, as the simulator, the SITL process and a board all run it.
 *
 *   gyro and accelerometer ADC counts -> qz_gyro (calibrated rates, specific force)
 *                   -> attitude: qz_ahrs (Quetzal's estimator, the default) or
 *                      qz_paper_attitude (the paper's RK4 on (1.9), gyro only)
 *                   -> OPEN_LOOP: the ground station's speed command to all motors (the paper);
 *                      STABILIZED / RATE: sticks -> qz_control (attitude -> rate PID -> torque)
 *                   -> qz_mixer -> thrust linearisation -> qz_esc (pulses)
 * with qz_supervisor deciding, every tick, whether the motors may run: arming checks, failsafes,
 * kill, and the motor test.
 *
 * The port owns the QzVehicle instance and calls qz_step once per gyro
 * sample with the time of that sample. Nothing here reads a clock.
 */
#ifndef QZ_VEHICLE_H
#define QZ_VEHICLE_H

#include <stdbool.h>
#include <stdint.h>
#include "qz_ahrs.h"
#include "qz_airframe.h"
#include "qz_control.h"
#include "qz_esc.h"
#include "qz_gyro.h"
#include "qz_math.h"
#include "qz_mixer.h"
#include "qz_paper_attitude.h"
#include "qz_status.h"
#include "qz_supervisor.h"

typedef enum {
    QZ_ESTIMATOR_QUETZAL = 0,     /* gyro + accelerometer, qz_ahrs */
    QZ_ESTIMATOR_PAPER = 1        /* gyro only, RK4 on (1.9), as the paper */
} QzEstimator;

/* Flight modes (reported in HEARTBEAT custom_mode; docs/modes.md). The values leave room for the
 * node's own states (motor test 1, calibrating 2). */
typedef enum {
    QZ_FLIGHT_OPEN_LOOP = 0,      /* the paper's speed command: one collective, no feedback */
    QZ_FLIGHT_STABILIZED = 3,     /* sticks -> roll/pitch angles and yaw rate, collective throttle */
    QZ_FLIGHT_RATE = 4            /* sticks -> body rates, collective throttle */
} QzFlightMode;

typedef struct {
    QzAirframe airframe;
    QzGyroSettings gyro;
    QzGyroSettings acc;           /* accelerometer front end: readings in m/s^2 */
    QzEstimator estimator;
    QzAhrsSettings ahrs;
    float imu_rate_hz;            /* the rate qz_step is called at (qz_ahrs runs at a fixed period) */
    uint8_t ahrs_divider;         /* the estimator updates every this many ticks, on the mean of their
                                     gyro and accelerometer samples (1: every tick; 1..16) */
    uint8_t control_divider;      /* the attitude and rate controllers run every this many ticks and
                                     their torque is held in between; the mixer and ESCs run every
                                     tick (1..16) */
    QzPaperAttitudeSettings attitude;
    QzMixerSettings mixer;
    QzEscSettings esc;
    uint32_t timer_clock_hz;      /* PWM timer tick rate, Hz */
    uint32_t timer_max_counts;    /* largest timer period, counts (0: no limit) */
    QzSupervisorSettings supervisor; /* arming checks, failsafes, motor-test caps */
    QzControlSettings control;    /* STABILIZED and RATE (needs imu_rate_hz above twice its D cut-off) */
    float battery_ref_v;          /* closed-loop modes scale the motor throttles by battery_ref_v / the
                                     measured pack voltage (motor speed ~ Kv * V * throttle), so a
                                     sagging pack gives the same thrust; 0: off, V */
    float level_rad[2];           /* board level: roll, pitch of the sensor board relative to the
                                     airframe (3-2-1, no yaw), rad, |angle| <= QZ_LEVEL_MAX_RAD; both
                                     gyro and accelerometer are rotated into the airframe by it
                                     (qz_vehicle_level_offsets measures it; docs/calibration.md) */
} QzVehicleSettings;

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
    bool link_ok;                 /* the ground link is present (the node measures it) */
    float battery_v;              /* pack voltage, V; not finite or <= 0: unknown */
    bool gyro_calibrated;         /* a gyro bias calibration was done (PREFLIGHT_CALIBRATION) */
    bool motor_test;              /* start a motor test this tick (disarmed only) ... */
    int8_t motor_test_motor;      /* ... of motor 0..3 ... */
    float motor_test_throttle;    /* ... at this throttle (capped by the supervisor) ... */
    float motor_test_s;           /* ... for this long (capped); throttle 0 or a disarm ends it */
} QzVehicleInputs;

typedef enum {
    QZ_VEHICLE_GYRO_SATURATED = 1,  /* a gyro axis is at an ADC rail */
    QZ_VEHICLE_ATTITUDE_SINGULAR = 2,/* the integrator stopped at pitch ~ 90 deg */
    QZ_VEHICLE_TIME_REJECTED = 4,   /* the sample time did not advance (sample not used), or jumped
                                       (the paper's integrator skips the step; the estimator,
                                       at its fixed period, uses the sample after the gap) */
    QZ_VEHICLE_ARM_REFUSED = 8,     /* an arm request was refused (supervisor.refused_check says why) */
    QZ_VEHICLE_THROTTLE_INVALID = 16,/* the throttle command was not finite; treated as 0 */
    QZ_VEHICLE_MIXER_LIMITED = 32,  /* the mixer had to move collective or limit torque */
    QZ_VEHICLE_ACC_SATURATED = 64,  /* an accelerometer axis is at an ADC rail */
    QZ_VEHICLE_SAMPLE_REJECTED = 128,/* the estimator did not use this gyro or accelerometer sample */
    QZ_VEHICLE_MODE_REFUSED = 256,  /* the requested mode is unknown or unavailable: OPEN_LOOP flown */
    QZ_VEHICLE_GYRO_STUCK = 512     /* the gyro counts have not changed (QZ_GYRO_STUCK_MS and _SAMPLES) */
} QzVehicleFlags;

typedef struct {
    QzGyroSample gyro;            /* this sample, converted */
    QzGyroSample acc;             /* ... the accelerometer's, m/s^2 in .rate */
    QzVec3 gyro_bias;             /* the estimator's gyro bias, rad/s (0 for the paper's) */
    bool at_rest;                 /* the estimator's rest detector */
    bool attitude_converged;      /* the estimator has had 2 tau_acc of accelerometer fixes */
    QzQuat q;                     /* attitude, body-to-NED (3-2-1 angles: qz_quat_to_euler, at
                                     the rate they are needed: telemetry, not every tick) */
    QzMixerOutput mix;            /* per-motor thrust */
    float motor_throttle[QZ_MOTOR_COUNT]; /* throttle sent to each ESC, [0, 1] */
    QzEscOutput esc;              /* PWM pulses */
    bool armed;
    uint8_t mode;                 /* QzFlightMode flown this tick */
    QzVec3 rate_sp;               /* body-rate setpoint, rad/s (closed-loop modes; 0 otherwise) */
    QzVec3 torque_nm;             /* torque demand to the mixer, N*m */
    QzSupervisorOutputs supervisor; /* state, events, refusal and failsafe of this tick */
    bool gyro_calibrated;         /* as the supervisor saw it this tick */
    uint32_t flags;               /* QzVehicleFlags of this tick */
} QzVehicleOutputs;

typedef struct {
    QzVehicleSettings settings;
    QzPaperAttitude attitude;
    QzAhrs ahrs;
    QzMixer mixer;
    QzControl control;
    bool control_available;       /* the loop rate allows the controller (see settings.control) */
    uint8_t ahrs_phase, control_phase; /* ticks since the last estimator / controller update */
    QzVec3 gyro_sum, acc_sum;     /* good samples since the last estimator update ... */
    uint8_t gyro_n, acc_n;        /* ... and how many */
    QzVec3 held_rate_sp, held_torque_nm; /* the controller's last outputs, between its updates */
    uint8_t mixer_saturation;     /* QZ_CONTROL_SAT_* of the last tick, for anti-windup */
    QzSupervisor supervisor;
    bool arm_input;               /* the arm input of the last tick (edges are requests) */
    bool rest_calibrated;         /* the estimator has estimated the bias at rest since boot */
    uint16_t last_gyro_counts[3];
    float gyro_same_s;            /* how long the gyro counts have not changed, s */
    uint16_t gyro_same_n;         /* ... and for how many samples (saturating) */
    uint64_t last_time_us;
    bool has_time;
    bool armed;
    bool level_on;                /* settings.level_rad is not zero: the sensors are rotated ... */
    QzMat3 level_rot;             /* ... by this board-to-airframe matrix */
} QzVehicle;

/* A gyro whose counts do not change on any axis for this long, and for this many samples, is stuck:
 * noise of a count or more per sample moves a live one within a few samples at a kHz, while at the
 * paper's 10 Hz a quiet sensor's counts may repeat for seconds, so both must hold. */
#define QZ_GYRO_STUCK_MS 500
#define QZ_GYRO_STUCK_SAMPLES 250

/* The largest board-level angle, rad (20 deg): a board mounted further off is a mounting error,
 * not a calibration (the estimator's rest detector and the ranges assume a roughly level board). */
#define QZ_LEVEL_MAX_RAD 0.35f

/* The paper's vehicle: GAUI 330X, its gyros and ESCs, a 1 kHz loop (the paper's 10 Hz is
 * imu_rate_hz = 10), estimator and controller every tick, Quetzal's estimator (the paper's RK4 with
 * h = 0.1 s selectable), a 1 MHz 32-bit timer. */
QzVehicleSettings qz_vehicle_default_settings(void);

/* QZ_ERR_ARG (vehicle untouched) when any module's settings are invalid. Starts disarmed, level. */
QzStatus qz_vehicle_init(QzVehicle *vehicle, const QzVehicleSettings *settings);

/*
 * Runs one tick. Always fills *out with safe outputs: disarmed, or on any
 * fault that makes the command meaningless, the ESCs get the stop pulse.
 * Arming happens on a rising request when every enforced arming check passes (qz_supervisor).
 * Returns QZ_OK, or the attitude module's status for this sample.
 */
QzStatus qz_step(QzVehicle *vehicle, const QzVehicleInputs *in, QzVehicleOutputs *out);

/*
 * A bench motor test on a disarmed tick: after qz_step has filled *out (every ESC at the stop
 * pulse), drives one motor (0..3) at throttle in [0, 1] (clamped) and leaves the others stopped.
 * The caller caps the throttle and the duration. QZ_ERR_ARG (out untouched) when the vehicle is
 * armed, the motor index is out of range or the throttle is not finite.
 */
QzStatus qz_vehicle_motor_test(const QzVehicle *vehicle, int motor, float throttle, QzVehicleOutputs *out);

/*
 * The board-to-airframe rotation matrix of level_rad (roll, pitch), so that
 * v_airframe = *out v_board. QZ_ERR_ARG (out untouched) unless both angles are finite and within
 * QZ_LEVEL_MAX_RAD.
 */
QzStatus qz_vehicle_level_rotation(const float level_rad[2], QzMat3 *out);

/*
 * The level_rad that would make the current estimate level ("level horizon"): the roll and pitch
 * of the sensor board's own attitude, composed exactly with the level_rad in use, so applying the
 * result and letting the estimator settle again gives roll = pitch = 0 (heading is kept).
 * QZ_ERR_ARG (out untouched) unless Quetzal's estimator is converged and has been still for
 * 3 tau_acc_s, the vehicle is disarmed and the result is within QZ_LEVEL_MAX_RAD.
 */
QzStatus qz_vehicle_level_offsets(const QzVehicle *vehicle, float out_rad[2]);

#endif
