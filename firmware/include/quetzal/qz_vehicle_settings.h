/*
 * What a vehicle is configured with (QzVehicleSettings: every module's settings, the loop rate and
 * its dividers), what it reports of a tick in bits (QzVehicleFlags), and the limits its stages share.
 * The parameter table (qz_params.h) maps each parameter onto a field here.
 */
#ifndef QZ_VEHICLE_SETTINGS_H
#define QZ_VEHICLE_SETTINGS_H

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

/* A gyro whose counts do not change on any axis for this long, and for this many samples, is stuck:
 * noise of a count or more per sample moves a live one within a few samples at a kHz, while at the
 * paper's 10 Hz a quiet sensor's counts may repeat for seconds, so both must hold. */
#define QZ_GYRO_STUCK_MS 500
#define QZ_GYRO_STUCK_SAMPLES 250

/* The largest board-level angle, rad (20 deg): a board mounted further off is a mounting error,
 * not a calibration (the estimator's rest detector and the ranges assume a roughly level board). */
#define QZ_LEVEL_MAX_RAD 0.35f

/* The range of the vehicle's own settings, declared once: qz_vehicle_init checks against these, and
 * the parameter table (qz_params.c) offers the same bounds to the ground station (IMU_RATE,
 * EST_RATE_DIV and CTL_RATE_DIV, BAT_V_REF from 0: off). */
#define QZ_VEHICLE_RATE_MIN_HZ 1.0f
#define QZ_VEHICLE_RATE_MAX_HZ 10000.0f
#define QZ_VEHICLE_DIVIDER_MIN 1
#define QZ_VEHICLE_DIVIDER_MAX 16
#define QZ_VEHICLE_BATTERY_REF_MAX_V 100.0f

/* The paper's vehicle: GAUI 330X, its gyros and ESCs, a 1 kHz loop (the paper's 10 Hz is
 * imu_rate_hz = 10), estimator and controller every tick, Quetzal's estimator (the paper's RK4 with
 * h = 0.1 s selectable), a 1 MHz 32-bit timer. */
QzVehicleSettings qz_vehicle_default_settings(void);

#endif
