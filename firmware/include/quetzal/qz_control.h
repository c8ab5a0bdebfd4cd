/*
 * The cascaded attitude controller: attitude error -> body-rate setpoint -> rate PID -> torque.
 *
 *   q, q_sp (body to NED) --attitude P, rate limits--> rate_sp (rad/s, body FRD)
 *   rate_sp, gyro rate    --PID + feed-forward-----> torque (N*m, body) --> qz_mixer_mix
 *   mixer thrust fraction --thrust linearisation----> ESC throttle      --> qz_esc_output
 *
 * Attitude error (after Brescianini, Hehn and D'Andrea 2013, written anew): the rotation
 * q_e = q^-1 * q_sp from the current body to the desired body, in body axes, is split as
 * q_e = q_tilt * q_yaw, q_tilt about an axis in the body x-y plane (the shortest turn that
 * brings the thrust axis onto the desired one) and q_yaw about body z. Each part becomes a
 * rotation vector of its exact angle (in [0, pi] for the tilt, (-pi, pi] for yaw), so a pure
 * roll error of a rad asks for a roll rate of att_p[0] * a; tilt and yaw have their own gains,
 * so a slow yaw never delays levelling. No Euler angles, hence no singularity; at exactly
 * 180 degrees the axis chosen is finite (see qz_control_attitude_error).
 *
 * Rate loop, per axis: torque = P e + I + D + FF with e = rate_sp - rate,
 *   D = -rate_d * d/dt(low-passed measured rate)  (on the measurement: no kick on a setpoint step),
 *   I = integral of rate_i * e, clamped to +-i_max_nm and held (it may only shrink) on an axis
 *       the mixer limited on the previous tick (anti-windup),
 *   FF = rate_ff * rate_sp.
 * Every setting is in physical units and the filter is discretised exactly from its cut-off,
 * so one tune serves any loop rate. Call qz_control_rate once per period dt_s given to init.
 *
 * Thrust linearisation (PX4's THR_MDL_FAC model): a motor's thrust fraction f in [0, 1] at
 * throttle u in [0, 1] is f = (1 - k) u + k u^2, k = thrust_model_factor in [0, 1]
 * (k = 1: thrust ~ throttle^2, k = 0: linear). The throttle for a mixer fraction solves it:
 * u = 2 f / ((1 - k) + sqrt((1 - k)^2 + 4 k f)), the root without cancellation at small k.
 */
#ifndef QZ_CONTROL_H
#define QZ_CONTROL_H

#include <stdbool.h>
#include <stdint.h>
#include "qz_math.h"
#include "qz_mixer.h"
#include "qz_status.h"

/* Axis bits of QzControl's saturation input: roll, pitch, yaw (body x, y, z). */
enum { QZ_CONTROL_SAT_ROLL = 1, QZ_CONTROL_SAT_PITCH = 2, QZ_CONTROL_SAT_YAW = 4 };

/* The range of each setting, declared once: qz_control_check_settings checks against these, and
 * the parameter table (qz_params.c) offers the same bounds to the ground station. Gains and limits
 * start at 0 (off) but for roll and pitch, which need feedback to stay up: their att_p and rate_p
 * start at QZ_CTL_FEEDBACK_MIN. thrust_model_factor is in [0, 1]. */
#define QZ_CTL_FEEDBACK_MIN 1e-9f
#define QZ_CTL_ATT_P_MAX 1000.0f          /* 1/s */
#define QZ_CTL_RATE_LIMIT_MIN_RAD_S 1e-3f /* rate_max_rad_s, stab_yaw_rate_rad_s, acro_rate_rad_s */
#define QZ_CTL_RATE_LIMIT_MAX_RAD_S 100.0f
#define QZ_CTL_RATE_P_MAX 100.0f          /* N*m/(rad/s) */
#define QZ_CTL_RATE_I_MAX 1000.0f         /* N*m/rad */
#define QZ_CTL_RATE_D_MAX 10.0f           /* N*m/(rad/s^2) */
#define QZ_CTL_RATE_FF_MAX 100.0f         /* N*m/(rad/s) */
#define QZ_CTL_I_LIMIT_MAX_NM 100.0f
#define QZ_CTL_D_CUTOFF_MIN_HZ 0.1f       /* and below the loop's Nyquist frequency (qz_control_init) */
#define QZ_CTL_D_CUTOFF_MAX_HZ 1000.0f
#define QZ_CTL_TILT_MIN_RAD 1e-3f
#define QZ_CTL_TILT_MAX_RAD 1.5707964f    /* pi/2 */

typedef struct {
    /* Attitude loop: body-rate setpoint per rad of error, 1/s (roll, pitch, yaw) */
    float att_p[3];
    float rate_max_rad_s[3];      /* attitude loop output limits, rad/s, > 0 */
    /* Rate loop, per axis (roll, pitch, yaw) */
    float rate_p[3];              /* N*m per rad/s of rate error */
    float rate_i[3];              /* N*m per rad of integrated rate error (N*m per rad/s per s) */
    float rate_d[3];              /* N*m per rad/s^2 of measured angular acceleration */
    float rate_ff[3];             /* N*m per rad/s of rate setpoint */
    float i_max_nm[3];            /* integrator bound, N*m */
    float d_cutoff_hz;            /* low-pass on the measured rate for the D term, Hz */
    /* Pilot's sticks */
    float max_tilt_rad;           /* STABILIZED: roll/pitch setpoint at full stick, (0, pi/2] */
    float stab_yaw_rate_rad_s;    /* STABILIZED: yaw rate at full yaw stick, rad/s */
    float acro_rate_rad_s[3];     /* RATE: body rates at full stick, rad/s */
    /* Motors */
    float thrust_model_factor;    /* THR_MDL_FAC k in [0, 1] (see above) */
} QzControlSettings;

typedef struct {
    QzVec3 p_nm, i_nm, d_nm, ff_nm; /* the terms, N*m */
    QzVec3 torque_nm;               /* their sum: the torque demand for the mixer, N*m */
} QzRateOutput;

typedef struct {
    QzControlSettings settings;
    /* Derived once from the settings and the period */
    float dt_s;
    float inv_dt;                 /* 1/s */
    float lp_alpha;               /* exact first-order low-pass step, 1 - exp(-2 pi fc dt) */
    /* State */
    QzVec3 integral_nm;           /* the integrators, N*m */
    QzVec3 rate_lp;               /* low-passed measured rate, rad/s */
    bool has_rate;                /* rate_lp holds a sample (the first gives no derivative) */
} QzControl;

/*
 * The default tune for the GAUI 330X on its gimbal stand, found with the simulator (docs/control.md):
 * 1 kHz loop, works with the paper's 50 Hz PWM ESCs and better with 400 Hz or OneShot125.
 */
QzControlSettings qz_control_default_settings(void);

/*
 * QZ_ERR_ARG when a setting is not finite or outside its QZ_CTL_* range above: gains >= 0 (att_p,
 * rate_p > 0 on roll and pitch), limits > 0, d_cutoff_hz in [0.1, 1000], max_tilt_rad in
 * (0, pi/2], k in [0, 1].
 */
QzStatus qz_control_check_settings(const QzControlSettings *settings);

/* QZ_ERR_ARG (control untouched) for bad settings, or a period outside (0, 1] s, or a cut-off
 * at or above the Nyquist frequency 0.5 / dt_s. Starts reset. */
QzStatus qz_control_init(QzControl *control, const QzControlSettings *settings, float dt_s);

/* Empties the integrators and forgets the filter (call while disarmed or landed). */
void qz_control_reset(QzControl *control);

/*
 * The error of attitude q against the setpoint q_sp (both unit, body to NED) as body-axis
 * rotation vectors: x, y the tilt part (angle in [0, pi] about an axis in the x-y plane), z the
 * yaw part (angle in (-pi, pi]), so that turning by them in that order reaches q_sp. Invariant
 * to the sign of either quaternion. At exactly 180 degrees of tilt the yaw split is undefined:
 * the whole error is then tilt; at 180 degrees of yaw the rate is +pi (turn right).
 */
QzVec3 qz_control_attitude_error(QzQuat q, QzQuat q_sp);

/* Rate setpoint for attitude q towards q_sp: att_p * error + rate_ff_rad_s, clamped to
 * +-rate_max_rad_s per axis. Non-finite input gives a zero rate setpoint. */
QzVec3 qz_control_attitude(const QzControl *control, QzQuat q, QzQuat q_sp, QzVec3 rate_ff_rad_s);

/*
 * The setpoint of STABILIZED for roll and pitch angles (rad, 3-2-1 order: pitch, then roll)
 * at the current heading of q, so that stick roll always banks towards the vehicle's right.
 */
QzQuat qz_control_tilt_setpoint(QzQuat q, float roll_rad, float pitch_rad);

/*
 * STABILIZED: sticks in [-1, 1] (clamped; NaN reads as centred) give roll and pitch setpoints of
 * stick * max_tilt_rad, controlled through the tilt error, and a yaw rate of
 * stick * stab_yaw_rate_rad_s (the heading is not held). Returns the rate setpoint.
 */
QzVec3 qz_control_stabilized(const QzControl *control, QzQuat q, float roll_stick, float pitch_stick,
                             float yaw_stick);

/* RATE: sticks in [-1, 1] (clamped; NaN reads as centred) -> stick * acro_rate_rad_s per axis. */
QzVec3 qz_control_rate_setpoint(const QzControlSettings *settings, float roll_stick, float pitch_stick,
                                float yaw_stick);

/*
 * One rate-loop period: torque demand for the rate setpoint and the measured body rate (rad/s,
 * bias-corrected gyro). saturated: QZ_CONTROL_SAT_* bits of the axes the mixer limited last tick
 * (qz_control_saturation). Non-finite input gives zero torque and leaves the state untouched.
 */
void qz_control_rate(QzControl *control, QzVec3 rate_sp, QzVec3 rate, uint8_t saturated,
                     QzRateOutput *out);

/* QZ_CONTROL_SAT_* bits from the mixer's QzMixFlags (a moved collective limits no axis). */
uint8_t qz_control_saturation(uint8_t mix_flags);

/* Throttle in [0, 1] for thrust fraction f (clamped to [0, 1]; NaN gives 0), factor k in [0, 1]. */
float qz_throttle_for_thrust(float fraction, float factor);
/* Thrust fraction (1 - k) u + k u^2 at throttle u (clamped to [0, 1]; NaN gives 0). */
float qz_thrust_for_throttle(float throttle, float factor);

/* Per-motor ESC throttle for the mixer's thrust fractions under factor k. */
void qz_control_motor_throttle(const QzMixerOutput *mix, float factor, float throttle[QZ_MOTOR_COUNT]);

#endif
