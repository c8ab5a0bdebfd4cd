/*
 * Private to the plant's sources: the integrator's state vector, the per-step
 * constants the derivatives read, and small double-precision vector helpers.
 * Not part of the contract (nothing outside sim/src includes it).
 */
#ifndef QS_PLANT_PRIV_H
#define QS_PLANT_PRIV_H

#include <math.h>
#include <stddef.h>

#include "qzsim/qs_plant.h"

/* The rigid-body state as RK4 sees it. The rotor speeds are not in it: their first-order
 * lag is solved exactly over each internal step (qs_plant.c), and each RK4 stage is handed
 * the rotors' wrench at its own time. */
enum {
    QS_X_POS = 0,   /* 3, NED (unused by the gimbal: derived from the attitude) */
    QS_X_VEL = 3,   /* 3, NED */
    QS_X_Q = 6,     /* 4, body-to-NED */
    QS_X_OMEGA = 10,/* 3, body */
    QS_NX = 13
};

/* Rate-table state: platform rate, angle, PID integral. */
enum { QS_T_RATE = 0, QS_T_ANGLE = 1, QS_T_INTEGRAL = 2, QS_NT = 3 };

/* What a derivative reads besides the state: the plant (parameters, coefficients and the
 * disturbances acting now) and what is fixed over one qs_plant_step call. */
typedef struct {
    const QsPlant *plant;
    const QsPlantCoeffs *c;
    double weight_n;                     /* m g */
} QsDeriv;

/* The rotors' total thrust (N, along -body z) and torque (N m, body) at one instant. */
typedef struct {
    double thrust;
    double torque[3];
} QsWrench;

/* ---- qs_powertrain.c ---------------------------------------------------------------- */
/* ESC throttle 0..1 for a duty, per motor (deadband, linear, clamp; NaN = off). */
double qs_esc_throttle(const QsVehicleParams *p, int motor, double duty_pct);
/* Steady-state rotor speed at motor voltage v (>= 0). */
double qs_motor_steady_speed(const QsVehicleParams *p, const QsPlantCoeffs *c, double v);
/* Each motor's steady speed at its throttle and the battery voltage of s. */
void qs_motor_targets(const QsVehicleParams *p, const QsPlantCoeffs *c, const QsPlantState *s,
                      double target[QS_MOTORS]);
/* Battery open-circuit voltage at a state of charge. */
double qs_battery_ocv(const QsVehicleParams *p, double soc);
/* Motor currents, battery current and voltage from the rotor speeds and soc of s. */
void qs_powertrain_update_outputs(const QsVehicleParams *p, const QsPlantCoeffs *c, QsPlantState *s);
/* Body-frame rotor positions of the frame type. */
void qs_rotor_positions(const QsVehicleParams *p, double x[QS_MOTORS], double y[QS_MOTORS]);

/* ---- qs_rigid.c --------------------------------------------------------------------- */
/* dx/dt at x, the rotors producing *rotors: free (and tethered) flight, and the gimbal. */
void qs_deriv_free(const QsDeriv *d, const QsWrench *rotors, const double *restrict x,
                   double *restrict dx);
void qs_deriv_gimbal(const QsDeriv *d, const QsWrench *rotors, const double *restrict x,
                     double *restrict dx);
/* Ground-contact and gimbal coefficients (documented in docs/simulator.md). */
void qs_rigid_coeffs(const QsVehicleParams *v, const QsMountParams *m, QsPlantCoeffs *c);
/* A crash beyond the gear's travel: clamps the position and the sinking speed. */
void qs_ground_bottom_out(double gear_h, double pos[3], double vel[3], const double q[4]);

/* ---- qs_table.c --------------------------------------------------------------------- */
/* The table's set-point at time t (profile value in force, 0 before the first entry). */
double qs_table_setpoint(const QsMountParams *m, double t);
/* The first profile time strictly after t (+inf when none). */
double qs_table_next_event(const QsMountParams *m, double t);
/* One RK4 step of the table over h at set-point sp; updates rate, angle, integral, outputs. */
void qs_table_step(QsPlant *plant, double sp, double h);
/* Body attitude for the current table angle. */
void qs_table_attitude(const QsPlant *plant, double q[4]);

/* ---- qs_params.c -------------------------------------------------------------------- */
/* 0 when valid, else -1 with a one-line reason in err. */
int qs_params_check(const QsVehicleParams *v, const QsMountParams *m, double max_step_s,
                    char *err, size_t err_len);

/* ---- helpers ------------------------------------------------------------------------ */
/* Depth of the contact point (the gear, or the top when upside down) below the floor, m.
 * Inline: every step asks it once or twice. */
static inline double qs_ground_penetration(double gear_h, const double pos[3], const double q[4])
{
    const double r33 = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]);
    return pos[2] + gear_h * fabs(r33);
}

static inline void qs_cross(const double a[3], const double b[3], double out[3])
{
    const double x = a[1] * b[2] - a[2] * b[1];
    const double y = a[2] * b[0] - a[0] * b[2];
    const double z = a[0] * b[1] - a[1] * b[0];
    out[0] = x;
    out[1] = y;
    out[2] = z;
}

/* Row-major body-to-world matrix of a unit quaternion [w, x, y, z]. */
static inline void qs_quat_to_mat(const double q[4], double r[3][3])
{
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    r[0][0] = 1.0 - 2.0 * (y * y + z * z);
    r[0][1] = 2.0 * (x * y - w * z);
    r[0][2] = 2.0 * (x * z + w * y);
    r[1][0] = 2.0 * (x * y + w * z);
    r[1][1] = 1.0 - 2.0 * (x * x + z * z);
    r[1][2] = 2.0 * (y * z - w * x);
    r[2][0] = 2.0 * (x * z - w * y);
    r[2][1] = 2.0 * (y * z + w * x);
    r[2][2] = 1.0 - 2.0 * (x * x + y * y);
}

/* r is a row-major 3x3 matrix passed flat (&m[0][0]): ISO C before C23 will not convert
 * double (*)[3] to const double (*)[3]. out = r v and out = r^T v. */
static inline void qs_mat_vec(const double *r, const double v[3], double out[3])
{
    for (int i = 0; i < 3; i++) {
        out[i] = r[3 * i] * v[0] + r[3 * i + 1] * v[1] + r[3 * i + 2] * v[2];
    }
}

static inline void qs_mat_t_vec(const double *r, const double v[3], double out[3])
{
    for (int i = 0; i < 3; i++) {
        out[i] = r[i] * v[0] + r[3 + i] * v[1] + r[6 + i] * v[2];
    }
}

/* Hamilton product a * b. */
static inline void qs_quat_mul(const double a[4], const double b[4], double out[4])
{
    const double w = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
    const double x = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
    const double y = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
    const double z = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
    out[0] = w;
    out[1] = x;
    out[2] = y;
    out[3] = z;
}

/* ---- shared by qs_plant_init.c and qs_plant.c (inline: the step calls them every time) ---- */
/* e^(-t/tau) at t = h/2 and h: the motor lag over an internal step. */
static inline void qs_lag_exact(double inv_tau, double h, double e[2])
{
    e[0] = exp(-0.5 * h * inv_tau);
    e[1] = exp(-h * inv_tau);
}

/* The gimbal's centre of mass, position and velocity in NED, from the attitude and body rate. */
static inline void qs_gimbal_com(const QsPlant *plant, const double q[4], const double om[3], double pos[3],
                                 double vel[3])
{
    double r[3][3], v_body[3];
    const double *rc = plant->mount.com_from_pivot_body_m;
    qs_quat_to_mat(q, r);
    qs_mat_vec(&r[0][0], rc, pos);
    for (int i = 0; i < 3; i++) pos[i] += plant->mount.pivot_ned_m[i];
    qs_cross(om, rc, v_body);
    qs_mat_vec(&r[0][0], v_body, vel);
}

#endif
