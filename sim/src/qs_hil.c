/* The simulator's half of hardware in the loop (see qs_hil.h). */
#include "qzsim/qs_hil.h"
#include "qs_error.h"
#include "qs_esc_pulse.h"
#include "qs_script.h"

#include <math.h>
#include <string.h>

/* Longer than any ESC frame (1 Hz is the slowest QZ_ESC_PWM allows, and the pulse fits in it). */
static const double MAX_PULSE_US = 100000.0;

/* The script's disturbances due now, then the sensors at the plant's state. */
static void sense(QsHil *h)
{
    qs_script_play(&h->script, h->commands, h->n_commands, h->t_s, &h->plant, &h->imu);
    double sf[3];
    qs_plant_specific_force(&h->plant, h->imu.params.imu_pos_body_m, sf);
    qs_imu_sample(&h->imu, h->plant.s.omega_body_rad_s, sf, h->ticks == 0 ? 0.0 : h->dt_s, &h->sample);
    h->time_us = qs_round_us(h->t_s);
}

int qs_hil_init(QsHil *hil, const QsScenario *sc, char *err, size_t err_len)
{
    if (hil == NULL || sc == NULL) {
        return qs_fail(err, err_len, "qs_hil_init: NULL argument");
    }
    const double rate_hz = sc->firmware_rate_hz;
    if (!(rate_hz > 0.0 && rate_hz <= 100000.0)) {
        return qs_fail(err, err_len, "firmware rate_hz must be in (0, 100000], got %g", rate_hz);
    }
    if (qz_esc_check_settings(&sc->firmware.esc) != QZ_OK) {
        return qs_fail(err, err_len, "the firmware's ESC settings are refused (qz_esc_check_settings)");
    }
    if (qs_script_check(sc->commands, sc->n_commands, err, err_len) != 0) {
        return -1;
    }
    memset(hil, 0, sizeof *hil);
    hil->esc = sc->firmware.esc;
    if (qs_script_rig(sc, &hil->esc, rate_hz, &hil->plant, &hil->imu, err, err_len) != 0) {
        return -1;
    }
    hil->commands = sc->commands;
    hil->n_commands = sc->n_commands;
    hil->dt_s = 1.0 / rate_hz;
    qs_script_start(&hil->script);
    sense(hil);
    return 0;
}

int qs_hil_step(QsHil *hil, const float pulse_us[4], char *err, size_t err_len)
{
    if (hil == NULL || pulse_us == NULL) {
        return qs_fail(err, err_len, "qs_hil_step: NULL argument");
    }
    QzEscOutput out;
    memset(&out, 0, sizeof out);
    for (int i = 0; i < 4; i++) {
        const double p = (double)pulse_us[i];
        if (!(p >= 0.0 && p < MAX_PULSE_US)) {
            return qs_fail(err, err_len, "motor %d: a pulse of %g us is not an ESC pulse", i + 1, p);
        }
        out.pulse_us[i] = pulse_us[i];
    }
    double duty[QS_MOTORS];
    qs_esc_pulse_duty(&hil->esc, &out, duty);
    qs_plant_set_duty(&hil->plant, duty);
    qs_plant_step(&hil->plant, hil->dt_s);
    hil->ticks++;
    /* From the tick count, as qs_run: no drift from summing dt. */
    hil->t_s = (double)hil->ticks * hil->dt_s;
    sense(hil);
    return 0;
}
