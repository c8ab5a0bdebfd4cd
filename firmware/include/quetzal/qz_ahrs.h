/*
 * Quetzal's attitude estimator: gyroscope + accelerometer, single precision.
 *
 * The idea (after Laidig and Seel's VQF, 2023, written anew here):
 *  - the gyro is integrated exactly into a strapdown attitude q_gyr, which only
 *    drifts slowly with the residual gyro bias;
 *  - the accelerometer is rotated into that almost-inertial frame and low-pass
 *    filtered there (time constant tau_acc_s). Linear accelerations of a body
 *    that does not travel far average out in that frame, while gravity stays put;
 *  - a yaw-free correction q_inc then turns the filtered vector onto the vertical,
 *    so the estimate is q = q_inc * q_gyr (body to NED, heading arbitrary);
 *  - the gyro bias is estimated on all three axes: fast while the sensor is at
 *    rest (rest detection on filtered gyro and accelerometer deviations), slowly
 *    during motion from the inclination corrections;
 *  - accelerometer samples that carry no usable specific force (NaN, zero,
 *    saturated) are kept out of the filter, and saturated or NaN gyro samples
 *    out of the integration. Samples whose norm is merely far from g are kept:
 *    rejecting them one-sidedly biases the average (measured on BROAD's
 *    translation trials), while the low-pass already averages them out.
 * Outputs are body-to-NED (or body-to-z-up); the heading has no absolute reference
 * (no magnetometer): the estimate starts at heading 0 and drifts only with the
 * residual vertical gyro bias.
 * Every setting is in physical units, so one tuning serves any sample rate.
 * Cost: no square root, division or transcendental function on a normal sample.
 */
#ifndef QZ_AHRS_H
#define QZ_AHRS_H

#include <stdbool.h>
#include <stdint.h>
#include "qz_math.h"
#include "qz_status.h"

/* The range of each setting on the vehicle, declared once: qz_ahrs_check_settings checks against
 * these (qz_vehicle_init calls it), and the parameter table (qz_params.c) offers the same bounds to
 * the ground station (EST_*). Lower ends not named here are 0 (off). qz_ahrs_init itself takes the
 * estimator's whole domain (positive time constants, thresholds and ranges, the latency up to
 * QZ_AHRS_LATENCY_MAX_S) for offline work on any log. */
#define QZ_AHRS_TAU_ACC_MIN_S 0.01f        /* and at least 2 sample periods (qz_ahrs_init) */
#define QZ_AHRS_TAU_ACC_MAX_S 100.0f
#define QZ_AHRS_TAU_RATE_MAX_RAD_S 10.0f
#define QZ_AHRS_BIAS_TAU_REST_MIN_S 0.01f
#define QZ_AHRS_BIAS_TAU_REST_MAX_S 1000.0f
#define QZ_AHRS_BIAS_TAU_MOTION_MAX_S 100000.0f
#define QZ_AHRS_BIAS_LIMIT_MAX_RAD_S 1.0f  /* bias_max_rad_s */
#define QZ_AHRS_REST_GYR_MIN_RAD_S 1e-4f
#define QZ_AHRS_REST_GYR_MAX_RAD_S 1.0f
#define QZ_AHRS_REST_ACC_MIN_MPS2 1e-3f
#define QZ_AHRS_REST_ACC_MAX_MPS2 10.0f
#define QZ_AHRS_REST_TIME_MAX_S 60.0f
#define QZ_AHRS_REST_TAU_MIN_S 0.01f
#define QZ_AHRS_REST_TAU_MAX_S 10.0f
#define QZ_AHRS_ACC_RANGE_MIN_MPS2 1.0f
#define QZ_AHRS_ACC_RANGE_MAX_MPS2 1000.0f
#define QZ_AHRS_GYRO_RANGE_MIN_RAD_S 0.1f
#define QZ_AHRS_GYRO_RANGE_MAX_RAD_S 100.0f
#define QZ_AHRS_GRAVITY_MIN_MPS2 9.7f      /* the Earth's surface, poles to equator and altitude */
#define QZ_AHRS_GRAVITY_MAX_MPS2 9.9f
#define QZ_AHRS_LATENCY_MAX_S 0.1f

typedef struct {
    float tau_acc_s;           /* accelerometer low-pass in the quasi-inertial frame, s (without rotation) */
    float tau_rate_ref_rad_s;  /* rotation-adaptive time constant: tau = tau_acc_s (1 + W / this)^(-1/3),
                                  W the horizontal rotation rate low-passed over tau_acc_s, rad/s
                                  (0: off, tau = tau_acc_s; see docs/attitude.md) */
    float bias_tau_rest_s;     /* bias estimate time constant while at rest, s */
    float bias_tau_motion_s;   /* bias estimate time constant in motion, s (0: off) */
    float bias_max_rad_s;      /* bias estimates are clamped to +-this, rad/s */
    float rest_gyr_rad_s;      /* rest: gyro deviation from its mean below this, rad/s
                                  (and the mean itself within bias_max_rad_s) */
    float rest_acc_mps2;       /* rest: accelerometer deviation below this, m/s^2 */
    float rest_time_s;         /* ... for at least this long, s */
    float rest_filter_tau_s;   /* low-pass used by rest detection, s */
    float acc_range_mps2;      /* |acc| at or above this on any axis is saturated: not used, m/s^2 */
    float gyro_range_rad_s;    /* |gyro| at or above this on any axis is saturated, rad/s */
    float gravity_mps2;        /* local gravity, m/s^2 */
    float latency_s;           /* the sensor's known delay, s: the output is predicted this far
                                  ahead along the gyro rate (0: no prediction). A calibration
                                  value like the bias, measured against a reference; not a tuning
                                  knob: a wrong value costs |rate| * error of attitude. */
} QzAhrsSettings;

typedef enum {
    QZ_AHRS_REJECT_ACC = 1,    /* this accelerometer sample was not used */
    QZ_AHRS_REJECT_GYRO = 2    /* this gyro sample was not integrated (NaN or saturated) */
} QzAhrsFlags;

typedef struct {
    QzAhrsSettings settings;
    /* Derived once from the settings and the sample period */
    float dt_s;
    float k_pos, k_vel;        /* the accelerometer low-pass's integration gains */
    float k_rest;              /* ... for rest_filter_tau_s */
    float k_rest_fast;         /* ... for the samples' own smoothing, rest_filter_tau_s / 5 */
    float k_bias_rest, k_bias_motion;
    float k_rate;              /* one-pole gain of the horizontal-rate low-pass (tau_acc_s) */
    float inv_rate_ref;        /* 1 / tau_rate_ref_rad_s (0: off), s/rad */
    float tau_gain_max;        /* cap on 1 + W / ref, so that tau stays >= 2 sample periods */
    /* State */
    QzQuat q_gyr;              /* body to quasi-inertial frame, strapdown */
    QzQuat q_inc;              /* quasi-inertial to earth, NED (so the output is one product) */
    QzVec3 acc_lp_i;           /* filtered specific force, quasi-inertial frame */
    QzVec3 acc_lp_rate;        /* its rate of change, m/s^3 */
    float inv_norm;            /* 1 / |acc_lp_i|, tracked by a Newton step per sample, s^2/m */
    float rate_h_lp;           /* W: low-passed horizontal rotation rate, rad/s */
    float tau_ratio;           /* tau / tau_acc_s = (1 + W / ref)^(-1/3), tracked by a Newton step */
    QzVec3 bias;               /* gyro bias estimate, rad/s, body */
    QzVec3 rate;               /* last bias-corrected body rate, rad/s */
    QzVec3 rest_gyr_lp, rest_acc_lp;   /* slow means (rest_filter_tau_s) */
    QzVec3 rest_gyr_f, rest_acc_f;     /* smoothed samples compared with them */
    float rest_s;              /* how long the rest criteria have held, s */
    float init_s;              /* time since the first accelerometer sample, s */
    bool initialised;
    uint8_t flags;             /* QzAhrsFlags of the last update */
} QzAhrs;

/* The general tune, for logs and offline work: tau_acc 6 s, rotation-adaptive with a 10 deg/s
 * reference, bias 3 s at rest / 300 s in motion, rest 2 deg/s and 0.5 m/s^2 for 1.5 s, no latency
 * compensation. */
QzAhrsSettings qz_ahrs_default_settings(void);

/* The vehicle's tune (qz_vehicle_default_settings): the general one with tau_acc 3 s, not
 * rotation-adaptive, so that a hovering vehicle's estimate carries less gyro drift and arms
 * (converged) after 6 s. docs/attitude.md compares the two. */
QzAhrsSettings qz_ahrs_flight_settings(void);

/* QZ_ERR_ARG when a setting is not finite or outside its QZ_AHRS_* range above: the vehicle's
 * ranges, which qz_vehicle_init and the parameter table hold to. */
QzStatus qz_ahrs_check_settings(const QzAhrsSettings *settings);

/* QZ_ERR_ARG (state untouched) for a setting outside the estimator's domain (a time constant,
 * threshold, range or gravity not positive, a latency outside [0, QZ_AHRS_LATENCY_MAX_S]; wider
 * than qz_ahrs_check_settings, for logs of any sensor), tau_acc_s under two sample periods, or a
 * sample period outside (0, 1] s. */
QzStatus qz_ahrs_init(QzAhrs *ahrs, const QzAhrsSettings *settings, float dt_s);

/* Forgets the attitude and the bias; keeps settings. */
void qz_ahrs_reset(QzAhrs *ahrs);

/* One sample: gyro rad/s and specific force m/s^2 (at rest it points up), body axes. */
void qz_ahrs_update(QzAhrs *ahrs, QzVec3 gyr, QzVec3 acc);

/* Body-to-NED attitude for body FRD axes (heading arbitrary), predicted by latency_s. */
QzQuat qz_ahrs_quat(const QzAhrs *ahrs);

/* The same attitude to an earth frame with z up (ENU-like: x, y swapped, z flipped from NED). */
QzQuat qz_ahrs_quat_zup(const QzAhrs *ahrs);

/* Tells the estimator that the sensor is not at rest whatever it measures (a vehicle with its
 * motors running): the rest detector starts over, so no slow motion is learned as gyro bias at the
 * fast rest rate; the slow in-motion bias estimate goes on. Call before each such update. */
void qz_ahrs_hold_rest(QzAhrs *ahrs);

/* True while the rest detector holds. */
bool qz_ahrs_at_rest(const QzAhrs *ahrs);

/* How long the rest criteria have held, s (0 while the sensor moves). */
float qz_ahrs_still_s(const QzAhrs *ahrs);

/* The accelerometer low-pass's time constant in use, s: tau_acc_s, shortened by fast horizontal
 * rotation when tau_rate_ref_rad_s > 0. */
float qz_ahrs_tau_acc(const QzAhrs *ahrs);

/* True once the estimate has had an accelerometer fix for 2 tau_acc_s. */
bool qz_ahrs_converged(const QzAhrs *ahrs);

#endif
