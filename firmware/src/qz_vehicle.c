/* One vehicle tick (qz_vehicle.h): the stages of qz_stages.h, in data-flow order. Each stage's
 * result lands in its field of the outputs, and each reads only the results before it. */
#include "quetzal/qz_vehicle.h"

QzStatus qz_step(QzVehicle *v, const QzVehicleInputs *in, QzVehicleOutputs *out)
{
    const QzVehicleSettings *s = &v->settings;
    QzImuSample *imu = &out->imu;
    QzEstimate *est = &out->estimate;
    QzDecision *dec = &out->decision;
    QzControlOutput *ctl = &out->control;
    QzMotorCommand *mc = &out->motors;
    QzSetpoint sp;

    qz_imu_update(&s->gyro, &s->acc, &v->level, in, imu);          /* counts -> calibrated, levelled */
    qz_estimate_update(&v->estimator, s, imu, v->armed, est);      /* v->armed: the last tick's decision */
    qz_setpoint_update(in, &sp);                                   /* the ground's demand, checked */
    qz_safety_update(&v->safety, s, in, imu, est, &sp, dec);       /* may the motors run, and how */
    qz_flight_update(&v->flight, s, &sp, imu, est, dec, v->mixer_saturation, ctl); /* mode flown, demand */
    qz_motors_update(&v->motors, s, dec, ctl, in->battery_v, mc);  /* per-motor throttle, and the gate */
    qz_esc_output_timed(&s->esc, &v->motors.esc, mc->run, mc->throttle, &out->esc); /* only what the gate lets run */

    v->armed = dec->armed;
    v->mixer_saturation = mc->saturation;
    out->armed = dec->armed;
    out->flags = imu->flags | est->flags | sp.flags | dec->flags | ctl->flags | mc->flags;
    return est->status;
}
