/*
 * The plant's set-up (qs_plant_init): the parameters checked, the per-step coefficients derived
 * once, and the starting state of each mount (docs/simulator.md). The stepping is in qs_plant.c.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "qs_plant_priv.h"

static int fail(char *err, size_t err_len, const char *msg)
{
    if (err != NULL && err_len > 0) snprintf(err, err_len, "%s", msg);
    return -1;
}

/* Minimal rotation taking the unit body axis a to world up (0, 0, -1): [1 + a.u, a x u]
 * normalised; for a pointing down (a.u = -1) any half-turn works, take one about body x. */
static void table_initial_attitude(const double a[3], double q0[4])
{
    const double c = -a[2];
    if (c < -1.0 + 1e-12) {
        q0[0] = 0.0;
        q0[1] = 1.0;
        q0[2] = 0.0;
        q0[3] = 0.0;
        return;
    }
    /* a x (0, 0, -1) = (-a_y, a_x, 0) */
    const double q[4] = {1.0 + c, -a[1], a[0], 0.0};
    const double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
    for (int i = 0; i < 4; i++) q0[i] = q[i] / n;
}

static const double kRadPerSPerRpm = 3.14159265358979323846 / 30.0;

static void derive_coeffs(QsPlant *p)
{
    const QsVehicleParams *v = &p->vehicle;
    QsPlantCoeffs *c = &p->c;
    c->inv_mass = 1.0 / v->mass_kg;
    for (int i = 0; i < 3; i++) c->inv_inertia[i] = 1.0 / v->inertia_kgm2[i];
    qs_rotor_positions(v, c->rotor_x_m, c->rotor_y_m);
    c->motor_kt = 1.0 / (v->kv_rpm_per_v * kRadPerSPerRpm);
    c->motor_quad_a = v->winding_resistance_ohm * v->km_nm_s2 / c->motor_kt;
    c->inv_tau_up = 1.0 / v->tau_up_s;
    c->inv_tau_down = 1.0 / v->tau_down_s;
    c->lag_step_s = p->max_step_s;
    qs_lag_exact(c->inv_tau_up, p->max_step_s, c->lag_up);
    qs_lag_exact(c->inv_tau_down, p->max_step_s, c->lag_down);
    c->esc_period_s = 1.0 / v->esc_rate_hz;
    c->inv_charge_as = 1.0 / (3600.0 * v->capacity_ah);
    qs_rigid_coeffs(v, &p->mount, c);
}

int qs_plant_init(QsPlant *plant, const QsVehicleParams *vehicle, const QsMountParams *mount,
                  double max_step_s, char *err, size_t err_len)
{
    if (plant == NULL) return fail(err, err_len, "plant: NULL plant");
    if (qs_params_check(vehicle, mount, max_step_s, err, err_len) != 0) return -1;

    QsPlant p;
    memset(&p, 0, sizeof p);
    p.vehicle = *vehicle;
    p.mount = *mount;
    p.max_step_s = max_step_s;
    p.next_esc_frame_s = 0.0; /* the first frame latches whatever is commanded at t = 0 */
    p.table_q0[0] = 1.0;
    derive_coeffs(&p);
    QsPlantState *s = &p.s;
    s->q[0] = 1.0;
    s->soc = vehicle->initial_soc;
    s->vbat_v = qs_battery_ocv(vehicle, s->soc);

    switch (mount->kind) {
    case QS_MOUNT_FREE:
    case QS_MOUNT_TETHER:
        /* On the floor, with the contact spring already carrying the weight (no bounce). */
        s->pos_ned_m[2] = -vehicle->gear_height_m + vehicle->mass_kg * vehicle->gravity_mps2 / p.c.ground_k;
        s->on_ground = true;
        break;
    case QS_MOUNT_GIMBAL:
        qs_gimbal_com(&p, s->q, s->omega_body_rad_s, s->pos_ned_m, s->vel_ned_mps);
        break;
    case QS_MOUNT_RATE_TABLE: {
        double *a = p.mount.table_axis_body;
        const double n = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        for (int i = 0; i < 3; i++) a[i] /= n;
        table_initial_attitude(a, p.table_q0);
        memcpy(s->q, p.table_q0, sizeof s->q);
        memcpy(s->pos_ned_m, p.mount.pivot_ned_m, sizeof s->pos_ned_m);
        s->table_setpoint_rad_s = qs_table_setpoint(&p.mount, 0.0);
        s->table_last_error = s->table_setpoint_rad_s;
        break;
    }
    }
    *plant = p;
    return 0;
}
