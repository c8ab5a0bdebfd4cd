/*
 * Board level ("level horizon", as QGroundControl's, PX4's SENS_BOARD_X_OFF / Y_OFF): the sensor
 * board's roll and pitch relative to the airframe, measured once at rest on a level surface and
 * then taken out of both sensors, so that the loop holds the airframe level, not the board.
 *
 * What it absorbs is whatever tilts the accelerometer's vertical at level: a board mounted
 * crooked, or an accelerometer bias or misalignment, which at level looks exactly like a tilt
 * (docs/calibration.md). The gyro is rotated with it, so both sensors keep one body frame.
 */
#include "quetzal/qz_euler.h"
#include "quetzal/qz_vehicle.h"

#include <math.h>

static bool level_angle_ok(float a) { return isfinite(a) && fabsf(a) <= QZ_LEVEL_MAX_RAD; }

/* The board frame is reached from the airframe's by pitch, then roll (3-2-1 with no yaw), so this
 * is the board-to-airframe quaternion qy(theta) * qx(phi). */
static QzQuat board_quat(float roll, float pitch)
{
    QzEuler e = {0.0f, pitch, roll};
    return qz_euler_to_quat(e);
}

QzStatus qz_vehicle_level_rotation(const float level_rad[2], QzMat3 *out)
{
    if (!level_angle_ok(level_rad[0]) || !level_angle_ok(level_rad[1])) {
        return QZ_ERR_ARG;
    }
    *out = qz_quat_to_mat3(board_quat(level_rad[0], level_rad[1]));
    return QZ_OK;
}

QzStatus qz_vehicle_level_offsets(const QzVehicle *v, float out_rad[2])
{
    /* Only a settled estimate of a still, disarmed vehicle says where the board's vertical is: a
     * moving one's low-passed accelerometer still carries the motion, and the paper's gyro-only
     * integrator has no vertical at all. Still for 3 tau_acc, not just at rest: the low-pass carries
     * the linear accelerations of a vehicle being set down for a few time constants (a 0.75 m slide
     * still tilts it by 0.16 deg 4 s later, by 0.03 deg after 3 tau_acc: test_vehicle_level.c). */
    const QzAhrs *ahrs = &v->estimator.ahrs;
    if (v->armed || v->settings.estimator != QZ_ESTIMATOR_QUETZAL || !qz_ahrs_converged(ahrs) ||
        !qz_ahrs_at_rest(ahrs) || qz_ahrs_still_s(ahrs) < 3.0f * ahrs->settings.tau_acc_s) {
        return QZ_ERR_ARG;
    }
    /* The estimate is of the airframe as the current level defines it; the board's own attitude is
     * that composed with the board's rotation (world <- airframe <- board). Its roll and pitch are
     * the new level: with them the airframe is the board turned back about its own heading. */
    QzQuat board = board_quat(v->settings.level_rad[0], v->settings.level_rad[1]);
    QzEuler e = qz_quat_to_euler(qz_quat_mul(qz_ahrs_quat(ahrs), board));
    if (!level_angle_ok(e.phi) || !level_angle_ok(e.theta)) {
        return QZ_ERR_ARG;
    }
    out_rad[0] = e.phi;
    out_rad[1] = e.theta;
    return QZ_OK;
}
