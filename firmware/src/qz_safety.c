/* The safety stage (qz_safety.h): facts and requests for qz_supervisor, and its decision. */
#include "quetzal/qz_safety.h"

#include <math.h>

QzStatus qz_safety_init(QzSafety *s, const QzSupervisorSettings *settings)
{
    QzSupervisor supervisor;
    if (qz_supervisor_init(&supervisor, settings) != QZ_OK) {
        return QZ_ERR_ARG;
    }
    s->supervisor = supervisor;
    s->arm_input = false;
    s->rest_calibrated = false;
    for (int i = 0; i < 3; i++) {
        s->last_gyro_counts[i] = 0u;
    }
    s->gyro_same_s = 0.0f;
    s->gyro_same_n = 0u;
    return QZ_OK;
}

/* Counts unchanged on all axes for QZ_GYRO_STUCK_MS and QZ_GYRO_STUCK_SAMPLES. */
static bool gyro_stuck(QzSafety *s, const uint16_t counts[3], float dt_s)
{
    bool same = counts[0] == s->last_gyro_counts[0] && counts[1] == s->last_gyro_counts[1] &&
                counts[2] == s->last_gyro_counts[2];
    s->gyro_same_s = same ? s->gyro_same_s + dt_s : 0.0f;
    s->gyro_same_n = same ? (uint16_t)(s->gyro_same_n < UINT16_MAX ? s->gyro_same_n + 1u : UINT16_MAX) : 0u;
    for (int i = 0; i < 3; i++) {
        s->last_gyro_counts[i] = counts[i];
    }
    return s->gyro_same_s * 1000.0f >= (float)QZ_GYRO_STUCK_MS && s->gyro_same_n >= QZ_GYRO_STUCK_SAMPLES;
}

static bool finite3(QzVec3 a) { return isfinite(a.x) && isfinite(a.y) && isfinite(a.z); }

void qz_safety_update(QzSafety *s, const QzVehicleSettings *vs, const QzVehicleInputs *in, const QzImuSample *imu,
                      const QzEstimate *est, const QzSetpoint *sp, QzDecision *out)
{
    const float dt_s = 1.0f / vs->imu_rate_hz;
    out->flags = 0;
    bool stuck = gyro_stuck(s, in->gyro_counts, dt_s);
    if (stuck) {
        out->flags |= QZ_VEHICLE_GYRO_STUCK;
    }
    /* The bias is known once the estimator has been at rest long enough to estimate it; the
     * paper's integrator relies on the rate-table calibration in the parameters instead. */
    if (est->at_rest) {
        s->rest_calibrated = true;
    }
    out->gyro_calibrated = vs->estimator == QZ_ESTIMATOR_PAPER || s->rest_calibrated || in->gyro_calibrated;

    QzQuat q = est->q;
    QzSupervisorFacts f;
    f.dt_s = dt_s;
    f.link_ok = in->link_ok;
    f.command_lost = in->command_lost;
    f.throttle = sp->throttle;
    f.gyro_calibrated = out->gyro_calibrated;
    f.gyro_fault = imu->gyro.saturated != 0 || !finite3(imu->gyro.rate) || stuck;
    f.estimator_converged = est->converged;
    f.estimate_finite = isfinite(q.w) && isfinite(q.x) && isfinite(q.y) && isfinite(q.z);
    f.cos_tilt = 1.0f - 2.0f * (q.x * q.x + q.y * q.y); /* R33 of body-to-NED */
    f.battery_v = in->battery_v;

    QzSupervisorRequests r;
    r.arm = in->arm && (!s->arm_input || in->arm_command);
    r.disarm = !in->arm && s->arm_input;
    r.kill = in->kill;
    r.motor_test = in->motor_test;
    r.motor_test_motor = in->motor_test_motor;
    r.motor_test_throttle = in->motor_test_throttle;
    r.motor_test_s = in->motor_test_s;
    s->arm_input = in->arm;

    qz_supervisor_step(&s->supervisor, &f, &r, &out->supervisor);
    out->armed = out->supervisor.state == QZ_SUP_ARMED;
    /* Disarmed only (a flying tick pays nothing): what an arm request would meet now. */
    out->arm_blocker = out->armed ? (int8_t)-1 : (int8_t)qz_supervisor_arm_blocker(&s->supervisor, &f);
    if (out->supervisor.events & QZ_SUP_EVENT_ARM_REFUSED) {
        out->flags |= QZ_VEHICLE_ARM_REFUSED;
    }
}
