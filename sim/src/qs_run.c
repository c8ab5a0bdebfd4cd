/* Firmware-in-the-loop lockstep runner (see qs_run.h). */
#include "qzsim/qs_run.h"
#include "qs_error.h"
#include "qs_esc_pulse.h"
#include "qs_script.h"

#include <math.h>
#include <string.h>

static size_t ticks_in(const QsScenario *sc)
{
    /* The small epsilon keeps duration * rate = 59.99999... from losing the last tick. */
    return (size_t)floor(sc->duration_s * sc->firmware_rate_hz + 1e-6);
}

static size_t log_every(const QsScenario *sc)
{
    double every = floor(sc->firmware_rate_hz / sc->log_rate_hz + 0.5);
    return every < 1.0 ? 1u : (size_t)every;
}

size_t qs_run_ticks(const QsScenario *sc)
{
    if (!(sc->firmware_rate_hz > 0.0) || !(sc->duration_s > 0.0)) {
        return 0;
    }
    return ticks_in(sc) + 1u;
}

size_t qs_log_rows(const QsScenario *sc)
{
    if (!(sc->firmware_rate_hz > 0.0) || !(sc->log_rate_hz > 0.0) || !(sc->duration_s > 0.0)) {
        return 0;
    }
    return ticks_in(sc) / log_every(sc) + 1u;
}

static int check(const QsScenario *sc, const QsLog *log, char *err, size_t err_len)
{
    if (!(sc->firmware_rate_hz > 0.0 && sc->firmware_rate_hz <= 100000.0)) {
        return qs_fail(err, err_len, "firmware rate_hz must be in (0, 100000], got %g", sc->firmware_rate_hz);
    }
    if (!(sc->duration_s > 0.0 && sc->duration_s <= 1e6)) {
        return qs_fail(err, err_len, "duration_s must be in (0, 1e6], got %g", sc->duration_s);
    }
    if (!(sc->log_rate_hz > 0.0 && sc->log_rate_hz <= sc->firmware_rate_hz)) {
        return qs_fail(err, err_len, "log_rate_hz must be in (0, firmware rate %g], got %g",
                    sc->firmware_rate_hz, sc->log_rate_hz);
    }
    if (qs_script_check(sc->commands, sc->n_commands, err, err_len) != 0) {
        return -1;
    }
    if (log->capacity < qs_log_rows(sc)) {
        return qs_fail(err, err_len, "log has room for %zu rows, the run needs %zu", log->capacity,
                    qs_log_rows(sc));
    }
    return 0;
}

static void collect(QsRunEvents *e, const QzVehicleOutputs *fw)
{
    e->flags |= fw->flags;
    e->events |= fw->decision.supervisor.events;
    e->failsafe = fw->decision.supervisor.failsafe >= 0 ? fw->decision.supervisor.failsafe : e->failsafe;
    e->refused_check = fw->decision.supervisor.refused_check >= 0 ? fw->decision.supervisor.refused_check : e->refused_check;
}

static const QsRunEvents kNoEvents = {0u, 0u, -1, -1};

static void record(QsLog *log, size_t row, double t, const QsPlant *p, const QsImuSample *imu,
                   const QzVehicleOutputs *fw, const QsRunEvents *ev)
{
    const QsPlantState *s = &p->s;
    if (log->t) log->t[row] = t;
    for (int i = 0; i < 3; i++) {
        if (log->pos) log->pos[3 * row + (size_t)i] = s->pos_ned_m[i];
        if (log->vel) log->vel[3 * row + (size_t)i] = s->vel_ned_mps[i];
        if (log->omega) log->omega[3 * row + (size_t)i] = s->omega_body_rad_s[i];
        if (log->gyro_raw) log->gyro_raw[3 * row + (size_t)i] = imu->gyro_counts[i];
        if (log->acc_raw) log->acc_raw[3 * row + (size_t)i] = imu->acc_counts[i];
    }
    if (log->euler_est) {
        QzEuler e = qz_quat_to_euler(fw->estimate.q);
        log->euler_est[3 * row + 0] = e.psi;
        log->euler_est[3 * row + 1] = e.theta;
        log->euler_est[3 * row + 2] = e.phi;
    }
    for (int i = 0; i < 4; i++) {
        if (log->q) log->q[4 * row + (size_t)i] = s->q[i];
        if (log->motor_w) log->motor_w[4 * row + (size_t)i] = s->motor_w_rad_s[i];
        if (log->esc_duty) log->esc_duty[4 * row + (size_t)i] = s->esc_duty_pct[i];
    }
    if (log->q_est) {
        log->q_est[4 * row + 0] = fw->estimate.q.w;
        log->q_est[4 * row + 1] = fw->estimate.q.x;
        log->q_est[4 * row + 2] = fw->estimate.q.y;
        log->q_est[4 * row + 3] = fw->estimate.q.z;
    }
    if (log->vbat) log->vbat[row] = s->vbat_v;
    if (log->ibat) log->ibat[row] = s->ibat_a;
    if (log->soc) log->soc[row] = s->soc;
    if (log->table_rate) log->table_rate[row] = s->table_rate_rad_s;
    if (log->table_setpoint) log->table_setpoint[row] = s->table_setpoint_rad_s;
    if (log->armed) log->armed[row] = fw->armed ? 1u : 0u;
    if (log->fw_flags) log->fw_flags[row] = ev->flags;
    if (log->sup_events) log->sup_events[row] = ev->events;
    if (log->failsafe) log->failsafe[row] = ev->failsafe;
    if (log->refused_check) log->refused_check[row] = ev->refused_check;
    if (log->flight_mode) log->flight_mode[row] = fw->control.mode;
}

int qs_run_start(QsRun *run, QsScenario *sc, QsLog *log, char *err, size_t err_len)
{
    if (check(sc, log, err, err_len) != 0) {
        return -1;
    }
    memset(run, 0, sizeof *run);
    QzVehicleSettings fw_settings = sc->firmware;
    fw_settings.imu_rate_hz = (float)sc->firmware_rate_hz; /* one IMU sample per tick */
    if (qz_vehicle_init(&run->fw, &fw_settings) != QZ_OK) {
        return qs_fail(err, err_len, "the firmware refused its settings (qz_vehicle_init)");
    }
    QsImuParams imu_params = sc->imu;
    imu_params.sample_rate_hz = sc->firmware_rate_hz; /* one IMU sample per tick */
    if (qs_imu_init(&run->imu, &imu_params, sc->seed, err, err_len) != 0) {
        return -1;
    }
    run->scenario = sc;
    run->log = log;
    run->dt_s = 1.0 / sc->firmware_rate_hz;
    run->ticks = ticks_in(sc) + 1u;
    run->every = log_every(sc);
    run->next = 0;
    run->until_log = 0;
    run->pending = kNoEvents;
    run->t0_s = sc->plant.s.time_s;
    qs_script_start(&run->script);
    log->count = 0;
    return 0;
}

/* Firmware tick k of the run, its log row when one is due, and the plant's step to tick k + 1.
 * Everything a tick reads or writes lives in run (or the scenario's plant and the log), so the
 * ticks of one call and of several give the same run. */
static void tick(QsRun *run, size_t k)
{
    QsScenario *sc = run->scenario;
    const double dt = run->dt_s;
    double t = (double)k * dt; /* from the tick count: no drift from summing dt */
    qs_script_play(&run->script, sc->commands, sc->n_commands, t, &sc->plant, &run->imu);

    double sf[3];
    qs_plant_specific_force(&sc->plant, run->imu.params.imu_pos_body_m, sf);
    QsImuSample sample;
    qs_imu_sample(&run->imu, sc->plant.s.omega_body_rad_s, sf, k == 0 ? 0.0 : dt, &sample);

    QzVehicleInputs in;
    memset(&in, 0, sizeof in);
    in.time_us = qs_round_us(t); /* t <= 1e6 s: well inside its range */
    memcpy(in.gyro_counts, sample.gyro_counts, sizeof in.gyro_counts);
    memcpy(in.acc_counts, sample.acc_counts, sizeof in.acc_counts);
    in.arm = run->script.arm;
    in.throttle = (float)run->script.throttle;
    in.mode = run->script.mode;
    in.link_ok = true; /* the script is the ground station, and it is always there */
    in.battery_v = (float)sc->plant.s.vbat_v;
    for (int i = 0; i < 3; i++) {
        in.stick[i] = (float)run->script.stick[i];
    }
    QzVehicleOutputs out;
    qz_step(&run->fw, &in, &out);

    double duty[QS_MOTORS];
    qs_esc_pulse_duty(&run->fw.settings.esc, &out.esc, duty);
    qs_plant_set_duty(&sc->plant, duty);

    collect(&run->pending, &out);
    if (run->until_log == 0) { /* k % every == 0, without a division per tick */
        record(run->log, run->log->count++, run->t0_s + t, &sc->plant, &sample, &out, &run->pending);
        run->pending = kNoEvents;
        run->until_log = run->every;
    }
    run->until_log--;
    if (k + 1u < run->ticks) {
        qs_plant_step(&sc->plant, dt);
    }
}

size_t qs_run_advance(QsRun *run, size_t max_ticks)
{
    size_t left = run->ticks - run->next;
    size_t n = max_ticks < left ? max_ticks : left;
    for (size_t i = 0; i < n; i++) {
        tick(run, run->next++);
    }
    return run->ticks - run->next;
}

int qs_run(QsScenario *sc, QsLog *log, char *err, size_t err_len)
{
    QsRun run;
    if (qs_run_start(&run, sc, log, err, err_len) != 0) {
        return -1;
    }
    (void)qs_run_advance(&run, run.ticks);
    return 0;
}
