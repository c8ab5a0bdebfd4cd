/* Script playback shared by qs_run, qs_sitl and qs_hil, and the steppers' plant and IMU set-up (see qs_script.h). */
#include "qs_script.h"
#include "qs_error.h"

#include <math.h>
#include <string.h>

int qs_script_check(const QsCommand *commands, size_t n, char *err, size_t err_len)
{
    if (n > 0 && commands == NULL) {
        return qs_fail(err, err_len, "%zu commands but no command array", n);
    }
    for (size_t i = 0; i < n; i++) {
        const QsCommand *c = &commands[i];
        if (!isfinite(c->t_s) || c->t_s < 0.0 || (i > 0 && c->t_s < commands[i - 1].t_s)) {
            return qs_fail(err, err_len, "command %zu: times must be finite, >= 0 and ascending", i);
        }
        if ((int)c->kind < (int)QS_CMD_ARM || (int)c->kind > (int)QS_CMD_STICKS) {
            return qs_fail(err, err_len, "command %zu: unknown kind %d", i, (int)c->kind);
        }
        if (c->kind == QS_CMD_MOTOR_EFFICIENCY && (c->index < 0 || c->index >= QS_MOTORS)) {
            return qs_fail(err, err_len, "command %zu: motor index %d is not 0..3", i, c->index);
        }
        if (c->kind == QS_CMD_MODE && c->index != QZ_FLIGHT_OPEN_LOOP && c->index != QZ_FLIGHT_STABILIZED &&
            c->index != QZ_FLIGHT_RATE) {
            return qs_fail(err, err_len, "command %zu: flight mode %d is not 0, 3 or 4", i, c->index);
        }
        if (c->kind == QS_CMD_STICKS && !(fabs(c->value[0]) <= 1.0 && fabs(c->value[1]) <= 1.0 &&
                                          fabs(c->value[2]) <= 1.0)) {
            return qs_fail(err, err_len, "command %zu: sticks must be in [-1, 1]", i);
        }
        if (c->kind == QS_CMD_SENSOR_FAULT && (c->index < 0 || c->index > 5)) {
            return qs_fail(err, err_len, "command %zu: sensor axis index %d is not 0..5", i, c->index);
        }
    }
    return 0;
}

void qs_script_start(QsScript *st)
{
    memset(st, 0, sizeof *st);
    st->force_until_s = -1.0;
    st->torque_until_s = -1.0;
}

void qs_script_play(QsScript *st, const QsCommand *commands, size_t n, double t, QsPlant *plant,
                    QsImu *imu)
{
    /* Half a microsecond of slack: a command at 1.0 s belongs to the tick at 1.0 s. */
    while (st->next < n && commands[st->next].t_s <= t + 5e-7) {
        const QsCommand *c = &commands[st->next++];
        switch (c->kind) {
        case QS_CMD_ARM:
            st->arm = c->value[0] != 0.0;
            break;
        case QS_CMD_THROTTLE:
            st->throttle = c->value[0];
            break;
        case QS_CMD_FORCE:
            memcpy(st->force_ned, c->value, sizeof st->force_ned);
            st->force_until_s = c->t_s + c->duration_s;
            break;
        case QS_CMD_TORQUE:
            memcpy(st->torque_body, c->value, sizeof st->torque_body);
            st->torque_until_s = c->t_s + c->duration_s;
            break;
        case QS_CMD_MOTOR_EFFICIENCY:
            plant->vehicle.motor_efficiency[c->index] = fmin(fmax(c->value[0], 0.0), 1.0);
            break;
        case QS_CMD_SENSOR_FAULT:
            qs_imu_set_fault(imu, c->index / 3, c->index % 3, (QsFault)(int)c->value[0]);
            break;
        case QS_CMD_TEMPERATURE:
            imu->params.temperature_c = c->value[0];
            break;
        case QS_CMD_MODE:
            st->mode = (uint8_t)c->index;
            break;
        case QS_CMD_STICKS:
            memcpy(st->stick, c->value, sizeof st->stick);
            break;
        }
    }
    for (int i = 0; i < 3; i++) {
        plant->force_ext_ned_n[i] = t < st->force_until_s - 5e-7 ? st->force_ned[i] : 0.0;
        plant->torque_ext_body_nm[i] = t < st->torque_until_s - 5e-7 ? st->torque_body[i] : 0.0;
    }
}

uint64_t qs_round_us(double t_s)
{
    const double x = t_s * 1e6;
    const uint64_t k = (uint64_t)x;
    return x - (double)k >= 0.5 ? k + 1u : k;
}

int qs_script_rig(const QsScenario *sc, const QzEscSettings *esc, double rate_hz, QsPlant *plant, QsImu *imu,
                  char *err, size_t err_len)
{
    *plant = sc->plant;
    QsVehicleParams vp = sc->plant.vehicle;
    vp.esc_rate_hz = (double)qz_esc_frame_rate_hz(esc, (float)rate_hz);
    if (vp.esc_rate_hz != sc->plant.vehicle.esc_rate_hz &&
        qs_plant_init(plant, &vp, &sc->plant.mount, sc->plant.max_step_s, err, err_len) != 0) {
        return -1;
    }
    QsImuParams imu_params = sc->imu;
    imu_params.sample_rate_hz = rate_hz;
    return qs_imu_init(imu, &imu_params, sc->seed, err, err_len);
}
