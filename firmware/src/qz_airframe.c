/* Rotor physics and the GAUI 330X parameter set (see qz_airframe.h, docs/airframe.md). */
#include "quetzal/qz_airframe.h"
#include "quetzal/qz_units.h"

#include <math.h>

static const float kRpmToRadS = 0.104719755f; /* 2*pi/60 */

float qz_gravity(void) { return QZ_G_MPS2; }

QzAirframe qz_airframe_gaui330x(void)
{
    /* Table 1 gives mass, props, battery, ESC and Kv; the rest is estimated in docs/airframe.md. */
    QzAirframe a = {
        .mass_kg = 0.400f,
        .inertia_kgm2 = {2.4e-3f, 2.4e-3f, 4.6e-3f},
        .arm_length_m = 0.165f,
        .prop_diameter_m = 0.2032f,
        .kf_n_s2 = 5.8e-6f,
        .km_nm_s2 = 7.7e-8f,
        .kv_rpm_per_v = 1050.0f,
        .battery_cells = 3.0f,
        .cell_nominal_v = 3.7f,
        .max_rotor_speed_rad_s = 920.0f,
        .frame = QZ_FRAME_PLUS,
    };
    return a;
}

QzMixerSettings qz_airframe_mixer_settings(const QzAirframe *a)
{
    QzMixerSettings s = {
        .frame = a->frame,
        .arm_length_m = a->arm_length_m,
        .torque_to_thrust_m = a->km_nm_s2 / a->kf_n_s2,
        .max_thrust_n = qz_rotor_thrust(a->kf_n_s2, a->max_rotor_speed_rad_s),
        .allow_collective_raise = false,
    };
    return s;
}

float qz_rotor_thrust(float kf_n_s2, float omega_rad_s) { return kf_n_s2 * omega_rad_s * omega_rad_s; }

float qz_rotor_speed_for_thrust(float kf_n_s2, float thrust_n)
{
    if (!(thrust_n > 0.0f) || !(kf_n_s2 > 0.0f)) {
        return 0.0f;
    }
    return sqrtf(thrust_n / kf_n_s2);
}

float qz_hover_thrust_per_rotor(float mass_kg) { return mass_kg * qz_gravity() / 4.0f; }

float qz_kv_speed_rpm(float kv_rpm_per_v, float volts) { return kv_rpm_per_v * volts; }

float qz_rpm_to_rad_s(float rpm) { return rpm * kRpmToRadS; }

float qz_rad_s_to_rpm(float rad_s) { return rad_s / kRpmToRadS; }
