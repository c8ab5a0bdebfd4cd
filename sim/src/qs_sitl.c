/* Externally stepped software in the loop (see qs_sitl.h). */
#include "qzsim/qs_sitl.h"
#include "qs_error.h"
#include "qs_esc_pulse.h"
#include "qs_script.h"

#include <math.h>
#include <string.h>

int qs_sitl_init(QsSitl *sitl, const QsScenario *sc, const QzParamStore *store, uint8_t system_id,
                 char *err, size_t err_len)
{
    if (sitl == NULL || sc == NULL) {
        return qs_fail(err, err_len, "qs_sitl_init: NULL argument");
    }
    if (qs_script_check(sc->commands, sc->n_commands, err, err_len) != 0) {
        return -1;
    }
    memset(sitl, 0, sizeof *sitl);
    if (qz_node_init(&sitl->node, store, system_id) != QZ_OK) {
        return qs_fail(err, err_len, "the firmware refused its parameters (qz_node_init)");
    }
    const double rate_hz = (double)sitl->node.vehicle.settings.imu_rate_hz;
    if (!(rate_hz > 0.0 && rate_hz <= 100000.0)) {
        return qs_fail(err, err_len, "the firmware's IMU rate %g Hz is not in (0, 100000]", rate_hz);
    }
    /* The firmware's parameters set the ESC frame rate and the tick, not the scenario's [firmware]. */
    if (qs_script_rig(sc, &sitl->node.vehicle.settings.esc, rate_hz, &sitl->plant, &sitl->imu, err, err_len) != 0) {
        return -1;
    }
    sitl->commands = sc->commands;
    sitl->n_commands = sc->n_commands;
    sitl->dt_s = 1.0 / rate_hz;
    qs_script_start(&sitl->script);
    return 0;
}

/* One firmware tick at sitl->t_s, then the plant to the next tick. */
static void tick(QsSitl *s, const QsSitlRx *rx, uint8_t *tx, size_t tx_capacity, size_t *tx_len)
{
    const double t = s->t_s;
    qs_script_play(&s->script, s->commands, s->n_commands, t, &s->plant, &s->imu);

    double sf[3];
    qs_plant_specific_force(&s->plant, s->imu.params.imu_pos_body_m, sf);
    QsImuSample sample;
    qs_imu_sample(&s->imu, s->plant.s.omega_body_rad_s, sf, s->ticks == 0 ? 0.0 : s->dt_s, &sample);

    QzNodeInputs in;
    in.time_us = qs_round_us(t);
    memcpy(in.gyro_counts, sample.gyro_counts, sizeof in.gyro_counts);
    memcpy(in.acc_counts, sample.acc_counts, sizeof in.acc_counts);
    in.battery_v = (float)s->plant.s.vbat_v;
    in.battery_a = (float)s->plant.s.ibat_a;
    in.rx = rx != NULL ? rx->stream : NULL;
    in.rx_len = rx != NULL ? rx->stream_len : 0u;
    in.rx_datagrams = rx != NULL ? rx->datagrams : NULL;
    in.rx_datagram_count = rx != NULL ? rx->n_datagrams : 0u;
    in.tx = tx;
    in.tx_capacity = tx_capacity;
    qz_node_step(&s->node, &in, &s->last);
    *tx_len = s->last.tx_len <= tx_capacity ? s->last.tx_len : tx_capacity;

    double duty[QS_MOTORS];
    qs_esc_pulse_duty(&s->node.vehicle.settings.esc, &s->last.vehicle.esc, duty);
    qs_plant_set_duty(&s->plant, duty);
    qs_plant_step(&s->plant, s->dt_s);
    s->ticks++;
    /* From the tick count, not a running sum: no drift over a long session. A rate parameter
     * changed at run time would move the period; the SITL keeps the one it started with. */
    s->t_s = (double)s->ticks * s->dt_s;
}

size_t qs_sitl_advance(QsSitl *sitl, double until_s, const QsSitlRx *rx, uint8_t *tx, size_t tx_capacity,
                       size_t *tx_len)
{
    size_t ran = 0, used = 0;
    while (sitl->t_s <= until_s + 5e-7 && tx_capacity - used >= QZ_NODE_TX_MIN_CAPACITY) {
        size_t wrote = 0;
        tick(sitl, ran == 0 ? rx : NULL, tx + used, tx_capacity - used, &wrote);
        used += wrote;
        ran++;
    }
    if (tx_len != NULL) {
        *tx_len = used;
    }
    return ran;
}
