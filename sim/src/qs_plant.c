/*
 * The plant's stepping: ESC latching, the stepping loop (RK4 in internal steps split at ESC
 * frames and rate-profile changes) and the specific force an accelerometer sees; the set-up is
 * in qs_plant_init.c. docs/simulator.md describes the model.
 */
#include <math.h>
#include <string.h>

#include "qs_plant_priv.h"

/* Event times within this of the clock count as reached (the clock accumulates rounding). */
static const double kTimeEps = 1e-9;

/* fmin is an out-of-line libm call under strict ISO C; both arguments are finite here. */
static inline double min2(double a, double b) { return a < b ? a : b; }

void qs_plant_set_duty(QsPlant *plant, const double duty_pct[QS_MOTORS])
{
    for (int i = 0; i < QS_MOTORS; i++) plant->duty_cmd_pct[i] = duty_pct[i];
}

static void latch_escs(QsPlant *plant)
{
    for (int i = 0; i < QS_MOTORS; i++) {
        plant->s.esc_duty_pct[i] = plant->duty_cmd_pct[i];
        plant->s.esc_throttle[i] = qs_esc_throttle(&plant->vehicle, i, plant->duty_cmd_pct[i]);
    }
    const double period = plant->c.esc_period_s;
    plant->next_esc_frame_s += period;
    /* Only if someone moved the clock: resynchronise rather than latch a burst of frames. */
    if (plant->next_esc_frame_s <= plant->s.time_s + kTimeEps) {
        plant->next_esc_frame_s = plant->s.time_s + period;
    }
}

/* Per rotor, its wrench per w^2 (thrust, roll, pitch, yaw torque) at the motor efficiencies
 * in force; interleaved, so that the sums below pair up in vector registers. */
typedef struct {
    double k[QS_MOTORS][4];
} RotorK;

static void setup_deriv(const QsPlant *plant, QsDeriv *d, RotorK *rk)
{
    const QsVehicleParams *v = &plant->vehicle;
    const QsPlantCoeffs *c = &plant->c;
    d->plant = plant;
    d->c = c;
    d->weight_n = v->mass_kg * v->gravity_mps2;
    for (int i = 0; i < QS_MOTORS; i++) {
        /* Efficiency is read at every step: the runner changes it mid-flight. Rotor k at body
         * (x, y, 0) pushing -F gives torque (-y F, x F, 0); spin as qs_rotor_wrench. */
        const double e = v->motor_efficiency[i], kf = e * v->kf_n_s2;
        rk->k[i][0] = kf;
        rk->k[i][1] = -c->rotor_y_m[i] * kf;
        rk->k[i][2] = c->rotor_x_m[i] * kf;
        rk->k[i][3] = (i % 2 == 0 ? -e : e) * v->km_nm_s2;
    }
}

static void rotor_wrench_at(const RotorK *rk, const double w[QS_MOTORS], QsWrench *out)
{
    const double w0 = w[0] * w[0], w1 = w[1] * w[1], w2 = w[2] * w[2], w3 = w[3] * w[3];
    double sum[4];
    for (int j = 0; j < 4; j++) {
        sum[j] = rk->k[0][j] * w0 + rk->k[1][j] * w1 + rk->k[2][j] * w2 + rk->k[3][j] * w3;
    }
    out->thrust = sum[0];
    out->torque[0] = sum[1];
    out->torque[1] = sum[2];
    out->torque[2] = sum[3];
}

/*
 * e^(-t/tau) at the middle and the end of an internal step h, speeding up and slowing down.
 * A full step takes the factors qs_plant_init worked out for H = max_step_s. The clock's
 * rounding makes many full steps differ from H by an ulp or so of the time: for those,
 * e^(-(h - H)/tau) = 1 - (h - H)/tau to within ((h - H)/tau)^2 / 2 < 1e-16 / 2, so the
 * product is the exponential to double rounding.
 */
static void lag_factors(const QsPlantCoeffs *c, double h, double up[2], double down[2])
{
    const double dh = h - c->lag_step_s;
    const double du = dh * c->inv_tau_up, dd = dh * c->inv_tau_down;
    if (!(fabs(du) <= 1e-8 && fabs(dd) <= 1e-8)) {
        qs_lag_exact(c->inv_tau_up, h, up);
        qs_lag_exact(c->inv_tau_down, h, down);
        return;
    }
    up[0] = c->lag_up[0] * (1.0 - 0.5 * du);
    up[1] = c->lag_up[1] * (1.0 - du);
    down[0] = c->lag_down[0] * (1.0 - 0.5 * dd);
    down[1] = c->lag_down[1] * (1.0 - dd);
}

typedef void (*DerivFn)(const QsDeriv *d, const QsWrench *rotors, const double *restrict x,
                        double *restrict dx);

/*
 * One internal step of the body and rotor speeds. The electrical operating point (battery
 * voltage, so each motor's target speed and time constant) is held over the step: it moves
 * on the time scale of the motor lag (30 ms and more), far slower than a step of <= 1 ms.
 * With it held, each rotor's lag dw/dt = (w_ss - w)/tau is linear with the exact solution
 * w(t) = w_ss + (w0 - w_ss) e^(-t/tau), so the rotor speeds are not RK4 states: the RK4 of
 * the body sees the rotors' wrench at each stage's own time (start, middle, end).
 */
static void body_step(QsPlant *plant, const QsDeriv *d, const RotorK *rk, DerivFn deriv, double h)
{
    QsPlantState *s = &plant->s;
    const QsVehicleParams *v = &plant->vehicle;
    const QsPlantCoeffs *c = &plant->c;
    double up[2], down[2], target[QS_MOTORS], w_mid[QS_MOTORS], w_end[QS_MOTORS];
    lag_factors(c, h, up, down);
    qs_motor_targets(v, c, s, target);
    for (int i = 0; i < QS_MOTORS; i++) {
        const double w0 = s->motor_w_rad_s[i];
        const double *e = target[i] >= w0 ? up : down;
        w_mid[i] = target[i] + (w0 - target[i]) * e[0];
        w_end[i] = target[i] + (w0 - target[i]) * e[1];
    }
    QsWrench rotors[3];
    rotor_wrench_at(rk, s->motor_w_rad_s, &rotors[0]);
    rotor_wrench_at(rk, w_mid, &rotors[1]);
    rotor_wrench_at(rk, w_end, &rotors[2]);

    double x0[QS_NX], xt[QS_NX], k1[QS_NX], k2[QS_NX], k3[QS_NX], k4[QS_NX];
    memcpy(x0 + QS_X_POS, s->pos_ned_m, 3 * sizeof(double));
    memcpy(x0 + QS_X_VEL, s->vel_ned_mps, 3 * sizeof(double));
    memcpy(x0 + QS_X_Q, s->q, 4 * sizeof(double));
    memcpy(x0 + QS_X_OMEGA, s->omega_body_rad_s, 3 * sizeof(double));

    /* Scalar loops on purpose: two-wide loads of a k just stored one element at a time by
     * the derivative would wait for those stores instead of being forwarded from them. */
    const double hh = 0.5 * h;
    deriv(d, &rotors[0], x0, k1);
    for (int i = 0; i < QS_NX; i++) xt[i] = x0[i] + hh * k1[i];
    deriv(d, &rotors[1], xt, k2);
    for (int i = 0; i < QS_NX; i++) xt[i] = x0[i] + hh * k2[i];
    deriv(d, &rotors[1], xt, k3);
    for (int i = 0; i < QS_NX; i++) xt[i] = x0[i] + h * k3[i];
    deriv(d, &rotors[2], xt, k4);
    const double h6 = h / 6.0;
    for (int i = 0; i < QS_NX; i++) xt[i] = x0[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);

    const double *q = xt + QS_X_Q;
    const double qn = 1.0 / sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (int i = 0; i < 4; i++) s->q[i] = q[i] * qn;
    memcpy(s->omega_body_rad_s, xt + QS_X_OMEGA, 3 * sizeof(double));
    for (int i = 0; i < QS_MOTORS; i++) {
        s->motor_w_rad_s[i] = w_end[i] > 0.0 ? w_end[i] : 0.0;
    }
    if (plant->mount.kind == QS_MOUNT_GIMBAL) {
        qs_gimbal_com(plant, s->q, s->omega_body_rad_s, s->pos_ned_m, s->vel_ned_mps);
    } else {
        memcpy(s->pos_ned_m, xt + QS_X_POS, 3 * sizeof(double));
        memcpy(s->vel_ned_mps, xt + QS_X_VEL, 3 * sizeof(double));
        qs_ground_bottom_out(v->gear_height_m, s->pos_ned_m, s->vel_ned_mps, s->q);
    }
    /* Charge drawn at the current of the step's start (exact for a constant current). */
    s->soc -= s->ibat_a * h * c->inv_charge_as;
    if (s->soc < 0.0) s->soc = 0.0;
    qs_powertrain_update_outputs(v, c, s);
}

void qs_plant_step(QsPlant *plant, double dt_s)
{
    if (!(dt_s > 0.0) || !isfinite(dt_s)) return;
    QsPlantState *s = &plant->s;
    const bool table = plant->mount.kind == QS_MOUNT_RATE_TABLE;
    QsDeriv d;
    RotorK rk;
    DerivFn deriv = plant->mount.kind == QS_MOUNT_GIMBAL ? qs_deriv_gimbal : qs_deriv_free;
    if (!table) setup_deriv(plant, &d, &rk);

    double v0[3], om0[3];
    memcpy(v0, s->vel_ned_mps, sizeof v0);
    memcpy(om0, s->omega_body_rad_s, sizeof om0);
    const double table_rate0 = s->table_rate_rad_s;
    const double t_end = s->time_s + dt_s;
    for (;;) {
        const double left = t_end - s->time_s;
        if (left <= 1e-12) break;
        if (s->time_s >= plant->next_esc_frame_s - kTimeEps) latch_escs(plant);
        /* the next event: a full step, an ESC frame, a profile change, or the end */
        double h = min2(plant->max_step_s, plant->next_esc_frame_s - s->time_s);
        if (table) h = min2(h, qs_table_next_event(&plant->mount, s->time_s) - s->time_s);
        h = min2(h, left);
        if (table) {
            qs_table_step(plant, qs_table_setpoint(&plant->mount, s->time_s), h);
        } else {
            body_step(plant, &d, &rk, deriv, h);
        }
        s->time_s = h >= left ? t_end : s->time_s + h;
    }
    s->time_s = t_end;

    /* The mean accelerations over the call: exactly what integrates back to the velocities.
     * (A call too short to step keeps the previous ones rather than a 0/0.) */
    const bool update_acc = dt_s >= 1e-9;
    const double inv_dt = update_acc ? 1.0 / dt_s : 0.0;
    if (table) {
        const double *ax = plant->mount.table_axis_body;
        const double rate_dot = (s->table_rate_rad_s - table_rate0) * inv_dt;
        qs_table_attitude(plant, s->q);
        for (int i = 0; i < 3; i++) {
            s->omega_body_rad_s[i] = s->table_rate_rad_s * ax[i];
            if (update_acc) s->alpha_body_rad_s2[i] = rate_dot * ax[i];
            s->acc_ned_mps2[i] = 0.0;
        }
        return;
    }
    for (int i = 0; i < 3 && update_acc; i++) {
        s->acc_ned_mps2[i] = (s->vel_ned_mps[i] - v0[i]) * inv_dt;
        s->alpha_body_rad_s2[i] = (s->omega_body_rad_s[i] - om0[i]) * inv_dt;
    }
    s->on_ground = plant->mount.kind != QS_MOUNT_GIMBAL &&
                   qs_ground_penetration(plant->vehicle.gear_height_m, s->pos_ned_m, s->q) > 0.0;
}

/* f = R^T (a - g) + alpha x r + omega x (omega x r), g = (0, 0, +g) in NED. R^T v is the
 * rotation by the conjugate quaternion (w, -u): v - 2w (u x v) + 2 u x (u x v), which is
 * fewer operations than building R. */
void qs_plant_specific_force(const QsPlant *plant, const double r_body_m[3], double out[3])
{
    const QsPlantState *s = &plant->s;
    const double *q = s->q;
    const double rel[3] = {s->acc_ned_mps2[0], s->acc_ned_mps2[1],
                           s->acc_ned_mps2[2] - plant->vehicle.gravity_mps2};
    double uv[3], t[3], ut[3], wr[3], wwr[3], ar[3];
    qs_cross(q + 1, rel, uv);
    for (int i = 0; i < 3; i++) t[i] = 2.0 * uv[i];
    qs_cross(q + 1, t, ut);
    qs_cross(s->omega_body_rad_s, r_body_m, wr);
    qs_cross(s->omega_body_rad_s, wr, wwr);
    qs_cross(s->alpha_body_rad_s2, r_body_m, ar);
    for (int i = 0; i < 3; i++) out[i] = rel[i] - q[0] * t[i] + ut[i] + ar[i] + wwr[i];
}
