/* The vehicle's defaults and its one-time set-up: every module's settings checked before the vehicle
 * changes (see qz_vehicle.h). Kept apart from the tick (qz_vehicle.c), which runs every sample. */
#include "quetzal/qz_vehicle.h"

QzVehicleSettings qz_vehicle_default_settings(void)
{
    QzVehicleSettings s;
    s.airframe = qz_airframe_gaui330x();
    s.gyro = qz_gyro_default_settings();
    s.acc = qz_acc_default_settings();
    s.estimator = QZ_ESTIMATOR_QUETZAL;
    s.ahrs = qz_ahrs_flight_settings(); /* not the general tune: a hover barely rotates (qz_ahrs.h) */
    /* A 1 kHz loop, the closed-loop modes' rate; the paper's 10 Hz (its 100 ms acquisition
     * period) is IMU_RATE 10 and still flies OPEN_LOOP. */
    s.imu_rate_hz = 1000.0f;
    s.ahrs_divider = 1u;
    s.control_divider = 1u;
    s.attitude = qz_paper_attitude_default_settings();
    s.mixer = qz_airframe_mixer_settings(&s.airframe);
    s.esc = qz_esc_default_settings();
    s.timer_clock_hz = 1000000u;
    s.timer_max_counts = 0u;
    s.supervisor = qz_supervisor_default_settings();
    s.control = qz_control_default_settings();
    s.battery_ref_v = 12.0f; /* the 3S pack under a hover load, fresh (docs/airframe.md) */
    s.level_rad[0] = s.level_rad[1] = 0.0f;
    return s;
}

QzStatus qz_vehicle_init(QzVehicle *v, const QzVehicleSettings *s)
{
    QzEstimatorState estimator;
    QzSafety safety;
    QzFlight flight;
    QzMotors motors;
    QzMat3 level_rot;
    /* Validate every stage before touching *v, so a bad set leaves the old vehicle intact. */
    if (!(s->imu_rate_hz >= QZ_VEHICLE_RATE_MIN_HZ && s->imu_rate_hz <= QZ_VEHICLE_RATE_MAX_HZ) ||
        s->ahrs_divider < QZ_VEHICLE_DIVIDER_MIN || s->ahrs_divider > QZ_VEHICLE_DIVIDER_MAX ||
        s->control_divider < QZ_VEHICLE_DIVIDER_MIN || s->control_divider > QZ_VEHICLE_DIVIDER_MAX ||
        (s->estimator != QZ_ESTIMATOR_QUETZAL && s->estimator != QZ_ESTIMATOR_PAPER) ||
        qz_gyro_check_settings(&s->gyro) != QZ_OK || qz_gyro_check_settings(&s->acc) != QZ_OK ||
        qz_ahrs_check_settings(&s->ahrs) != QZ_OK || qz_estimate_init(&estimator, s) != QZ_OK ||
        qz_motors_init(&motors, s) != QZ_OK ||
        qz_safety_init(&safety, &s->supervisor) != QZ_OK ||
        !(s->battery_ref_v >= 0.0f && s->battery_ref_v <= QZ_VEHICLE_BATTERY_REF_MAX_V) ||
        qz_flight_init(&flight, s) != QZ_OK ||
        qz_vehicle_level_rotation(s->level_rad, &level_rot) != QZ_OK) {
        return QZ_ERR_ARG;
    }
    v->settings = *s;
    v->level.on = s->level_rad[0] != 0.0f || s->level_rad[1] != 0.0f;
    v->level.rot = level_rot;
    v->estimator = estimator;
    v->safety = safety;
    v->flight = flight;
    v->motors = motors;
    v->mixer_saturation = 0u;
    v->armed = false;
    return QZ_OK;
}
