/*
 * The paper's attitude integrator (§III): 3-2-1 Euler angles from body
 * rates by fourth-order Runge-Kutta on the kinematic ODE (1.9).
 *
 * Gyro samples arrive at the acquisition rate (the paper: every 0.1 s). Each
 * update advances the angles from the previous sample time to this one in
 * ceil(dt / step_s) equal RK4 steps. RK4 needs the rate at the start, middle
 * and end of every step, which were not all measured (erratum 6); the
 * `rates` setting says where they come from:
 *   QZ_RK4_HOLD   - the sample just read is held over the whole interval,
 *                   as the paper's loop does (read the gyros, then step);
 *   QZ_RK4_LINEAR - rates are interpolated linearly between the previous
 *                   and the current sample (the first update holds).
 * Gyro-only integration drifts with the gyro bias; it is kept as the paper's
 * reference method, not as the vehicle's estimator of choice.
 */
#ifndef QZ_PAPER_ATTITUDE_H
#define QZ_PAPER_ATTITUDE_H

#include <stdbool.h>
#include "qz_euler.h"
#include "qz_math.h"
#include "qz_status.h"

typedef enum {
    QZ_RK4_HOLD = 0,
    QZ_RK4_LINEAR = 1
} QzRk4Rates;

/* The range of each setting, declared once: qz_paper_attitude_check_settings checks against these,
 * and the parameter table (qz_params.c) offers the same bounds to the ground station. The two are
 * also bound to each other: at most 10000 RK4 steps per sample, max_dt_s / step_s <= 10000. */
#define QZ_RK4_STEP_MIN_S 1e-4f
#define QZ_RK4_STEP_MAX_S 10.0f
#define QZ_RK4_MAX_DT_MIN_S 1e-3f
#define QZ_RK4_MAX_DT_MAX_S 100.0f

typedef struct {
    float step_s;      /* RK4 step h, s; the paper: 0.1. Range [1e-4, 10] */
    QzRk4Rates rates;  /* how rates between samples are obtained */
    float max_dt_s;    /* a sample interval above this is refused (QZ_ERR_TIME), s; default 1.
                          Range [1e-3, 100] */
} QzPaperAttitudeSettings;

typedef struct {
    QzPaperAttitudeSettings settings;
    QzEuler euler;     /* current 3-2-1 angles, rad */
    QzVec3 last_rate;  /* previous sample, rad/s (for QZ_RK4_LINEAR) */
    bool has_last_rate;
    bool singular;     /* the last update stopped at the pitch singularity */
} QzPaperAttitude;

/* The paper's settings: h = 0.1 s, hold, max_dt 1 s. */
QzPaperAttitudeSettings qz_paper_attitude_default_settings(void);

/* QZ_ERR_ARG when a setting is not finite or outside its QZ_RK4_* range, or a sample interval of
 * max_dt_s would take more than 10000 steps. */
QzStatus qz_paper_attitude_check_settings(const QzPaperAttitudeSettings *settings);

/* Starts at `initial`; QZ_ERR_ARG (state untouched) on bad settings or angles. */
QzStatus qz_paper_attitude_init(QzPaperAttitude *att, const QzPaperAttitudeSettings *settings,
                                QzEuler initial);

/* Back to `initial`, keeping the settings. */
void qz_paper_attitude_reset(QzPaperAttitude *att, QzEuler initial);

/*
 * Integrates the body rate omega (rad/s, sampled now) over the dt (s) since
 * the previous sample. QZ_ERR_ARG for a non-finite rate, QZ_ERR_TIME for
 * dt <= 0 or dt > max_dt_s: the sample is dropped and the state is unchanged.
 * QZ_ERR_SINGULAR when a step reaches |pitch| ~ 90 deg: the angles stay as
 * they were before this update and `singular` is set until an update succeeds.
 */
QzStatus qz_paper_attitude_update(QzPaperAttitude *att, QzVec3 omega, float dt);

/* Current attitude as a body-to-world quaternion. */
QzQuat qz_paper_attitude_quat(const QzPaperAttitude *att);

#endif
