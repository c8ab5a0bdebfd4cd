/* The vehicle tick's safety: facts for qz_supervisor from the sensors and the estimate, the arm
 * input's edges as requests, and the motor test (see qz_vehicle.h, qz_supervisor.h). */
#include "qz_vehicle_priv.h"

#include <math.h>

/* Counts unchanged on all axes for QZ_GYRO_STUCK_MS and QZ_GYRO_STUCK_SAMPLES (see qz_vehicle.h). */
static bool gyro_stuck(QzVehicle *v, const QzVehicleInputs *in, float dt_s)
{
    bool same = in->gyro_counts[0] == v->last_gyro_counts[0] && in->gyro_counts[1] == v->last_gyro_counts[1] &&
                in->gyro_counts[2] == v->last_gyro_counts[2];
    v->gyro_same_s = same ? v->gyro_same_s + dt_s : 0.0f;
    v->gyro_same_n = same ? (uint16_t)(v->gyro_same_n < UINT16_MAX ? v->gyro_same_n + 1u : UINT16_MAX) : 0u;
    for (int i = 0; i < 3; i++) {
        v->last_gyro_counts[i] = in->gyro_counts[i];
    }
    return v->gyro_same_s * 1000.0f >= (float)QZ_GYRO_STUCK_MS && v->gyro_same_n >= QZ_GYRO_STUCK_SAMPLES;
}

static bool finite3(QzVec3 a) { return isfinite(a.x) && isfinite(a.y) && isfinite(a.z); }

void qz_vehicle_supervise(QzVehicle *v, const QzVehicleInputs *in, float throttle, QzVehicleOutputs *out,
                          uint32_t *flags)
{
    const float dt_s = 1.0f / v->settings.imu_rate_hz;
    bool stuck = gyro_stuck(v, in, dt_s);
    if (stuck) {
        *flags |= QZ_VEHICLE_GYRO_STUCK;
    }
    /* The bias is known once the estimator has been at rest long enough to estimate it; the
     * paper's integrator relies on the rate-table calibration in the parameters instead. */
    if (out->at_rest) {
        v->rest_calibrated = true;
    }
    out->gyro_calibrated = v->settings.estimator == QZ_ESTIMATOR_PAPER || v->rest_calibrated || in->gyro_calibrated;

    QzQuat q = out->q;
    QzSupervisorFacts f;
    f.dt_s = dt_s;
    f.link_ok = in->link_ok;
    f.throttle = throttle;
    f.gyro_calibrated = out->gyro_calibrated;
    f.gyro_fault = out->gyro.saturated != 0 || !finite3(out->gyro.rate) || stuck;
    f.estimator_converged = out->attitude_converged;
    f.estimate_finite = isfinite(q.w) && isfinite(q.x) && isfinite(q.y) && isfinite(q.z);
    f.cos_tilt = 1.0f - 2.0f * (q.x * q.x + q.y * q.y); /* R33 of body-to-NED */
    f.battery_v = in->battery_v;

    QzSupervisorRequests r;
    r.arm = in->arm && (!v->arm_input || in->arm_command);
    r.disarm = !in->arm && v->arm_input;
    r.kill = in->kill;
    r.motor_test = in->motor_test;
    r.motor_test_motor = in->motor_test_motor;
    r.motor_test_throttle = in->motor_test_throttle;
    r.motor_test_s = in->motor_test_s;
    v->arm_input = in->arm;

    qz_supervisor_step(&v->supervisor, &f, &r, &out->supervisor);
    v->armed = out->supervisor.state == QZ_SUP_ARMED;
    out->armed = v->armed;
    if (out->supervisor.events & QZ_SUP_EVENT_ARM_REFUSED) {
        *flags |= QZ_VEHICLE_ARM_REFUSED;
    }
}

void qz_vehicle_apply_motor_test(const QzVehicle *v, QzVehicleOutputs *out)
{
    if (out->supervisor.state == QZ_SUP_MOTOR_TEST) {
        /* Refused only for a motor index the supervisor has already checked: nothing to do then. */
        (void)qz_vehicle_motor_test(v, out->supervisor.motor_test_motor, out->supervisor.motor_test_throttle, out);
    }
}
