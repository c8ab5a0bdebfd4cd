/* The parameter table: names, ranges, defaults, and the settings it produces. */
#include <string.h>

#include "qz_test.h"
#include "quetzal/qz_link.h"
#include "quetzal/qz_params.h"

static int find(const char *name) { return qz_params_find(name); }

static void every_name_is_short_unique_and_found_again(void)
{
    size_t n = qz_params_count();
    QZ_CHECK(n > 60 && n <= QZ_PARAMS_MAX);
    for (size_t i = 0; i < n; i++) {
        QzParamInfo a;
        QZ_CHECK(qz_params_info(i, &a) == QZ_OK);
        QZ_CHECK(strlen(a.name) >= 1 && strlen(a.name) <= QZ_PARAM_NAME_LEN);
        QZ_CHECK(find(a.name) == (int)i);
        QZ_CHECK(a.min_value <= a.default_value && a.default_value <= a.max_value);
        for (size_t j = i + 1; j < n; j++) {
            QzParamInfo b;
            qz_params_info(j, &b);
            QZ_CHECK(strcmp(a.name, b.name) != 0 && strcmp(a.path, b.path) != 0);
        }
    }
    QzParamInfo info;
    QZ_CHECK(qz_params_info(n, &info) == QZ_ERR_ARG);
    QZ_CHECK(find("NO_SUCH_PARAM") == -1);
}

static float default_of(const char *name)
{
    QzParamInfo info;
    qz_params_info((size_t)find(name), &info);
    return info.default_value;
}

static void defaults_are_the_papers_values(void)
{
    /* Table 2's ESC limits, identity calibration in rad/s per deg/s, the 0.5 s failsafe. */
    QZ_CHECK_NEAR(default_of("ESC_MIN_DUTY1"), 5.4, 1e-6);
    QZ_CHECK_NEAR(default_of("ESC_MIN_DUTY3"), 5.5, 1e-6);
    QZ_CHECK_NEAR(default_of("ESC_MIN_DUTY4"), 6.0, 1e-6);
    QZ_CHECK_NEAR(default_of("ESC_MAX_DUTY2"), 7.6, 1e-6);
    QZ_CHECK_NEAR(default_of("ESC_RATE"), 50.0, 0.0);
    QZ_CHECK_NEAR(default_of("CAL_GYRO_M00"), 3.14159265358979 / 180.0, 1e-9);
    QZ_CHECK_NEAR(default_of("CAL_GYRO_M01"), 0.0, 0.0);
    QZ_CHECK_NEAR(default_of("CAL_GYRO_Z1"), 1.35, 1e-6);
    QZ_CHECK_NEAR(default_of("CAL_ACC_UNIT"), 1.0, 0.0);
    QZ_CHECK_NEAR(default_of("FS_LINK_TIMEOUT"), 3.0, 0.0); /* three missed 1 Hz ground heartbeats */
    QZ_CHECK_NEAR(default_of("FS_CMD_TIMEOUT"), 0.5, 0.0);  /* the paper's fast stop on the speed command */
    QZ_CHECK_NEAR(default_of("FS_CMD_ACTION"), 0.0, 0.0);
    QZ_CHECK_NEAR(default_of("FS_LINK_ACTION"), 0.0, 0.0);
    QZ_CHECK_NEAR(default_of("SR_HEARTBEAT"), 1.0, 0.0);
    /* Not the paper's 10 Hz: issue 7 makes the loop 1 kHz by default (10 is still in range). */
    QZ_CHECK_NEAR(default_of("IMU_RATE"), 1000.0, 0.0);
}

static void paths_are_the_keys_quetzal_params_writes(void)
{
    /* python/quetzal/calib/params.py writes these keys under "firmware". */
    const char *keys[] = {"gyro.cal_matrix[0][1]", "gyro.cal_matrix[2][2]", "gyro.cal_bias[0]",
                          "gyro.adc_vref_v", "gyro.adc_full_scale", "gyro.zero_rate_v[1]",
                          "gyro.sensitivity_v_per_unit[2]", "gyro.reading_unit_rad_s",
                          "esc.min_duty_pct[2]", "esc.max_duty_pct[3]"};
    for (size_t k = 0; k < sizeof keys / sizeof keys[0]; k++) {
        bool found = false;
        for (size_t i = 0; i < qz_params_count(); i++) {
            QzParamInfo info;
            qz_params_info(i, &info);
            found = found || strcmp(info.path, keys[k]) == 0;
        }
        if (!found) {
            printf("  no parameter for %s\n", keys[k]);
        }
        QZ_CHECK(found);
    }
}

static void default_set_flies_exactly_as_the_default_vehicle(void)
{
    QzParams p;
    qz_params_defaults(&p);
    QzVehicleSettings got, want = qz_vehicle_default_settings();
    QzLinkSettings link;
    QZ_CHECK(qz_params_apply(&p, &got, &link) == QZ_OK);
    QzVehicle a, b;
    QZ_CHECK(qz_vehicle_init(&a, &got) == QZ_OK);
    QZ_CHECK(qz_vehicle_init(&b, &want) == QZ_OK);
    /* The same inputs through both, armed at a changing throttle: bit-identical outputs. */
    unsigned seed = 7u;
    for (int k = 0; k < 200; k++) {
        QzVehicleInputs in;
        memset(&in, 0, sizeof in);
        in.time_us = 1000u * (uint64_t)k; /* the default 1 kHz loop */
        for (int i = 0; i < 3; i++) {
            in.gyro_counts[i] = (uint16_t)qz_test_uniform(&seed, 380.0f, 460.0f);
            in.acc_counts[i] = (uint16_t)qz_test_uniform(&seed, 200.0f, 800.0f);
        }
        in.arm = true;
        in.throttle = k < 5 ? 0.0f : qz_test_uniform(&seed, 0.0f, 1.0f);
        QzVehicleOutputs oa, ob;
        qz_step(&a, &in, &oa);
        qz_step(&b, &in, &ob);
        QZ_CHECK(memcmp(&oa.estimate.q, &ob.estimate.q, sizeof oa.estimate.q) == 0);
        QZ_CHECK(memcmp(oa.esc.pulse_us, ob.esc.pulse_us, sizeof oa.esc.pulse_us) == 0);
        QZ_CHECK(oa.armed == ob.armed && oa.flags == ob.flags);
    }
    QZ_CHECK_NEAR(link.failsafe_timeout_s, 3.0, 0.0);
    QZ_CHECK_NEAR(link.command_timeout_s, 0.5, 0.0);
    QZ_CHECK(got.estimator == want.estimator && got.mixer.frame == want.mixer.frame);
    QZ_CHECK(got.gyro.adc_full_scale == 1023 && got.mixer.allow_collective_raise == false);
}

static void set_checks_range_type_and_finiteness(void)
{
    QzParams p;
    qz_params_defaults(&p);
    size_t esc = (size_t)find("ESC_MAX_DUTY1"), frame = (size_t)find("MIX_FRAME");
    QZ_CHECK(qz_params_set(&p, esc, 8.0f) == QZ_OK);
    QZ_CHECK_NEAR(p.value[esc], 8.0, 0.0);
    QZ_CHECK(qz_params_set(&p, esc, 95.0f) == QZ_ERR_ARG);
    QZ_CHECK(qz_params_set(&p, esc, NAN) == QZ_ERR_ARG);
    QZ_CHECK(qz_params_set(&p, esc, INFINITY) == QZ_ERR_ARG);
    QZ_CHECK_NEAR(p.value[esc], 8.0, 0.0);
    QZ_CHECK(qz_params_set(&p, frame, 0.5f) == QZ_ERR_ARG); /* an INT32 parameter */
    QZ_CHECK(qz_params_set(&p, frame, 1.0f) == QZ_OK);
    QZ_CHECK(qz_params_set(&p, qz_params_count(), 1.0f) == QZ_ERR_ARG);
    QzVehicleSettings v;
    QzLinkSettings l;
    QZ_CHECK(qz_params_apply(&p, &v, &l) == QZ_OK);
    QZ_CHECK(v.mixer.frame == QZ_FRAME_X);
    QZ_CHECK_NEAR(v.esc.max_duty_pct[0], 8.0, 0.0);
}

static void apply_refuses_what_the_modules_refuse(void)
{
    QzParams p;
    qz_params_defaults(&p);
    /* Each in range alone, but min above max is refused by qz_esc. */
    QZ_CHECK(qz_params_set(&p, (size_t)find("ESC_MIN_DUTY2"), 8.0f) == QZ_OK);
    QzVehicleSettings v = qz_vehicle_default_settings();
    v.supervisor.arm_max_throttle = 0.123f;
    QzLinkSettings l;
    QZ_CHECK(qz_params_apply(&p, &v, &l) == QZ_ERR_ARG);
    QZ_CHECK_NEAR(v.supervisor.arm_max_throttle, 0.123, 1e-7); /* untouched */
}

/* describe is info without the default: every other field the same, for every row. */
static void describe_is_info_without_the_default(void)
{
    for (size_t i = 0; i < qz_params_count(); i++) {
        QzParamInfo a, d;
        QZ_CHECK(qz_params_info(i, &a) == QZ_OK && qz_params_describe(i, &d) == QZ_OK);
        QZ_CHECK(a.name == d.name && a.path == d.path && a.unit == d.unit && a.type == d.type);
        QZ_CHECK(a.min_value == d.min_value && a.max_value == d.max_value && isnan(d.default_value));
    }
    QzParamInfo x;
    QZ_CHECK(qz_params_describe(qz_params_count(), &x) == QZ_ERR_ARG);
}

/* The supervisor's ranges are declared once (qz_supervisor.h): each end of a table row's range is
 * a set the supervisor takes. MOT_TEST_MAX_S used to differ ([0.1, 60] s in the table, [0, 600] s
 * in qz_supervisor_init). */
static void the_supervisors_table_ranges_are_the_ones_it_checks(void)
{
    int rows = 0;
    for (size_t i = 0; i < qz_params_count(); i++) {
        QzParamInfo info;
        QZ_CHECK(qz_params_info(i, &info) == QZ_OK);
        if (strncmp(info.path, "supervisor.", 11) != 0 || info.type != QZ_PARAM_FLOAT) {
            continue;
        }
        rows++;
        const float ends[2] = {info.min_value, info.max_value};
        for (int e = 0; e < 2; e++) {
            QzParams p;
            qz_params_defaults(&p);
            QZ_CHECK(qz_params_set(&p, i, ends[e]) == QZ_OK);
            QzVehicleSettings vs = qz_vehicle_default_settings();
            QzSupervisor sup;
            QzLinkSettings ls;
            QZ_CHECK(qz_params_apply(&p, &vs, &ls) == QZ_OK);
            QZ_CHECK(qz_supervisor_init(&sup, &vs.supervisor) == QZ_OK);
        }
    }
    QZ_CHECK(rows == 9);
    QzSupervisorSettings s = qz_supervisor_default_settings();
    QzSupervisor sup;
    s.motor_test_max_s = 0.0f; /* outside the table's [0.1, 60]: the supervisor refuses it too */
    QZ_CHECK(qz_supervisor_init(&sup, &s) == QZ_ERR_ARG);
}

/* A module's own check of the settings qz_params_apply made from a parameter set. */
typedef QzStatus (*ModuleCheck)(const QzVehicleSettings *vs, const QzLinkSettings *ls);

static bool listed(const char *name, const char *const *names)
{
    for (; names != NULL && *names != NULL; names++) {
        if (strcmp(name, *names) == 0) {
            return true;
        }
    }
    return false;
}

/* Each end of each table row whose path starts with prefix (NULL: the vehicle's own fields, whose
 * paths have no '.'), the rows in skip (NULL-terminated) apart, set alone on the defaults: it must
 * be taken by qz_params_apply and by the module's check, so a table wider than its module fails.
 * Returns the number of rows tried. */
static int table_ends_are_taken(const char *prefix, const char *const *skip, ModuleCheck check)
{
    int rows = 0;
    for (size_t i = 0; i < qz_params_count(); i++) {
        QzParamInfo info;
        QZ_CHECK(qz_params_info(i, &info) == QZ_OK);
        bool mine = prefix != NULL ? strncmp(info.path, prefix, strlen(prefix)) == 0 : strchr(info.path, '.') == NULL;
        if (!mine || listed(info.name, skip)) {
            continue;
        }
        rows++;
        const float ends[2] = {info.min_value, info.max_value};
        for (int e = 0; e < 2; e++) {
            QzParams p;
            qz_params_defaults(&p);
            QZ_CHECK(qz_params_set(&p, i, ends[e]) == QZ_OK);
            QzVehicleSettings vs = qz_vehicle_default_settings();
            QzLinkSettings ls = qz_link_default_settings();
            bool applied = qz_params_apply(&p, &vs, &ls) == QZ_OK;
            bool checked = applied && check(&vs, &ls) == QZ_OK;
            if (!checked) {
                printf("  %s = %.9g refused by %s\n", info.name, (double)ends[e],
                       applied ? "its module's check" : "qz_params_apply");
            }
            QZ_CHECK(checked);
        }
    }
    return rows;
}

static QzStatus control_check(const QzVehicleSettings *vs, const QzLinkSettings *ls)
{
    (void)ls;
    return qz_control_check_settings(&vs->control);
}

/* The controller's ranges are declared once (qz_control.h). CTL_D_CUTOFF was [0.1, 1000] Hz in
 * the table and [0.1, 1e5] Hz in qz_control_check_settings; the table's holds. CTL_ATT_P_R/P and
 * CTL_RATE_P_R/P started at 0 in the table, which the controller refuses (roll and pitch need
 * feedback); they start at QZ_CTL_FEEDBACK_MIN now. CTL_D_CUTOFF's upper end is also coupled to
 * the loop rate (below Nyquist, qz_control_init), but the check and the vehicle take it at any
 * rate: the controller is then unavailable, not refused. */
static void the_controllers_table_ranges_are_the_ones_it_checks(void)
{
    QZ_CHECK(table_ends_are_taken("control.", NULL, control_check) == 28);
    QzControlSettings s = qz_control_default_settings();
    s.d_cutoff_hz = 1001.0f; /* outside the table's range: the controller refuses it too */
    QZ_CHECK(qz_control_check_settings(&s) == QZ_ERR_ARG);
    s = qz_control_default_settings();
    s.att_p[0] = 0.0f;
    QZ_CHECK(qz_control_check_settings(&s) == QZ_ERR_ARG);
}

static QzStatus esc_check(const QzVehicleSettings *vs, const QzLinkSettings *ls)
{
    (void)ls;
    return qz_esc_check_settings(&vs->esc);
}

/* The ESC's ranges are declared once (qz_esc.h). ESC_STOP_DUTY was [0.1, 90] % in the table and
 * (0, min duty] in qz_esc_check_settings; the table's lower end holds. Skipped: the duties, each
 * bound to the others (stop <= min < max), so that no end is a set alone; their common ends are
 * tried together below. ESC_OS_RATE's ends are tried; between 0 (one frame per tick) and
 * QZ_ESC_ONESHOT_RATE_MIN_HZ the check refuses what the row cannot leave out. */
static void the_escs_table_ranges_are_the_ones_it_checks(void)
{
    static const char *const coupled[] = {"ESC_STOP_DUTY", "ESC_MIN_DUTY1", "ESC_MIN_DUTY2", "ESC_MIN_DUTY3",
                                          "ESC_MIN_DUTY4", "ESC_MAX_DUTY1", "ESC_MAX_DUTY2", "ESC_MAX_DUTY3",
                                          "ESC_MAX_DUTY4", NULL};
    QZ_CHECK(table_ends_are_taken("esc.", coupled, esc_check) == 3);
    QzParams p;
    qz_params_defaults(&p);
    QZ_CHECK(qz_params_set(&p, (size_t)find("ESC_STOP_DUTY"), QZ_ESC_DUTY_MIN_PCT) == QZ_OK);
    for (int m = 0; m < 4; m++) {
        char name[16];
        snprintf(name, sizeof name, "ESC_MIN_DUTY%d", m + 1);
        QZ_CHECK(qz_params_set(&p, (size_t)find(name), QZ_ESC_DUTY_MIN_PCT) == QZ_OK);
        snprintf(name, sizeof name, "ESC_MAX_DUTY%d", m + 1);
        QZ_CHECK(qz_params_set(&p, (size_t)find(name), QZ_ESC_DUTY_MAX_PCT) == QZ_OK);
    }
    QzVehicleSettings vs;
    QzLinkSettings ls;
    QZ_CHECK(qz_params_apply(&p, &vs, &ls) == QZ_OK && qz_esc_check_settings(&vs.esc) == QZ_OK);
    QzEscSettings s = qz_esc_default_settings();
    s.stop_duty_pct = 0.05f; /* below the table's range: the ESC check refuses it too */
    QZ_CHECK(qz_esc_check_settings(&s) == QZ_ERR_ARG);
}

static QzStatus gyro_check(const QzVehicleSettings *vs, const QzLinkSettings *ls)
{
    (void)ls;
    return qz_gyro_check_settings(&vs->gyro);
}

static QzStatus acc_check(const QzVehicleSettings *vs, const QzLinkSettings *ls)
{
    (void)ls;
    return qz_gyro_check_settings(&vs->acc);
}

/* The front end's ranges are declared once (qz_gyro.h), for the gyro and the accelerometer alike.
 * The table held CAL_*_M [-10, 10], B [-1000, 1000], Z [0, 10] V, S [1e-6, 1], VREF [0.5, 50] V and
 * UNIT [1e-6, 100]; qz_gyro_check_settings only asked for finite values, a non-zero sensitivity of
 * either sign, VREF in (0, 100) V and UNIT > 0. The table's hold, but for the sensitivity's sign:
 * a chain whose output falls with the rate is real (the calibration lab fits them), so S is
 * [-1, 1] with magnitudes under 1e-6 refused by the check, a hole the row cannot show. */
static void the_front_ends_table_ranges_are_the_ones_it_checks(void)
{
    QZ_CHECK(table_ends_are_taken("gyro.", NULL, gyro_check) == 21);
    QZ_CHECK(table_ends_are_taken("acc.", NULL, acc_check) == 21);
    QzGyroSettings s = qz_gyro_default_settings();
    s.sensitivity_v_per_unit[1] = -s.sensitivity_v_per_unit[1]; /* either sign */
    QZ_CHECK(qz_gyro_check_settings(&s) == QZ_OK);
    s.sensitivity_v_per_unit[1] = 1e-7f; /* in the hole about 0 */
    QZ_CHECK(qz_gyro_check_settings(&s) == QZ_ERR_ARG);
    s = qz_gyro_default_settings();
    s.adc_vref_v = 60.0f; /* outside the table's range: refused too */
    QZ_CHECK(qz_gyro_check_settings(&s) == QZ_ERR_ARG);
    s = qz_gyro_default_settings();
    s.cal_matrix[2][0] = 10.5f;
    QZ_CHECK(qz_gyro_check_settings(&s) == QZ_ERR_ARG);
}

static QzStatus mixer_check(const QzVehicleSettings *vs, const QzLinkSettings *ls)
{
    (void)ls;
    QzMixer m;
    return qz_mixer_init(&m, &vs->mixer);
}

/* The mixer's ranges are declared once (qz_mixer.h). The table held MIX_ARM_LEN [0.01, 5] m,
 * MIX_YAW_K [1e-5, 1] m and MIX_MAX_THRUST [0.01, 1000] N; qz_mixer_init took (0, 10) m, (0, 1) m
 * and (0, 1e4) N, so it refused the table's MIX_YAW_K = 1: the table's hold. */
static void the_mixers_table_ranges_are_the_ones_it_checks(void)
{
    QZ_CHECK(table_ends_are_taken("mixer.", NULL, mixer_check) == 5);
    QzMixerSettings s = qz_mixer_default_settings();
    QzMixer m;
    s.arm_length_m = 6.0f; /* outside the table's range: the mixer refuses it too */
    QZ_CHECK(qz_mixer_init(&m, &s) == QZ_ERR_ARG);
}

static QzStatus paper_attitude_check(const QzVehicleSettings *vs, const QzLinkSettings *ls)
{
    (void)ls;
    return qz_paper_attitude_check_settings(&vs->attitude);
}

/* The paper's integrator's ranges are declared once (qz_paper_attitude.h). The table held
 * EST_RK4_STEP [1e-4, 10] s and EST_RK4_MAX_DT [1e-3, 100] s; the check took (0, 10] s and
 * (0, 3600] s: the table's hold. The two rows are also bound to each other (at most 10000 steps per
 * sample), but each end alone, on the other's default, is within that. */
static void the_paper_integrators_table_ranges_are_the_ones_it_checks(void)
{
    QZ_CHECK(table_ends_are_taken("attitude.", NULL, paper_attitude_check) == 3);
    QzPaperAttitudeSettings s = qz_paper_attitude_default_settings();
    s.max_dt_s = 200.0f; /* outside the table's range: the integrator refuses it too */
    QZ_CHECK(qz_paper_attitude_check_settings(&s) == QZ_ERR_ARG);
}

static QzStatus vehicle_check(const QzVehicleSettings *vs, const QzLinkSettings *ls)
{
    (void)ls;
    QzVehicle v;
    return qz_vehicle_init(&v, vs);
}

/* The vehicle's own ranges are declared once (qz_vehicle_settings.h; the board level's is
 * QZ_LEVEL_MAX_RAD). IMU_RATE was [1, 10000] Hz in the table and [1, 100000] Hz in qz_vehicle_init:
 * the table's holds. The estimator's tau_acc_s and the controller's D cut-off are bound to the rate
 * too, but the defaults leave room at either end. */
static void the_vehicles_table_ranges_are_the_ones_it_checks(void)
{
    QZ_CHECK(table_ends_are_taken(NULL, NULL, vehicle_check) == 7);
    QzVehicleSettings s = qz_vehicle_default_settings();
    QzVehicle v;
    s.imu_rate_hz = 20000.0f; /* outside the table's range: the vehicle refuses it too */
    QZ_CHECK(qz_vehicle_init(&v, &s) == QZ_ERR_ARG);
}

static QzStatus ahrs_check(const QzVehicleSettings *vs, const QzLinkSettings *ls)
{
    (void)ls;
    QzAhrs a;
    if (qz_ahrs_check_settings(&vs->ahrs) != QZ_OK) {
        return QZ_ERR_ARG;
    }
    return qz_ahrs_init(&a, &vs->ahrs, (float)vs->ahrs_divider / vs->imu_rate_hz);
}

/* The estimator's vehicle ranges are declared once (qz_ahrs.h). The table held every EST_* row
 * below (EST_TAU_ACC [0.01, 100] s ... EST_GRAVITY [9.7, 9.9] m/s^2); qz_ahrs_init took any positive
 * (or non-negative) value and still does, for offline work; qz_ahrs_check_settings, which the
 * vehicle calls, holds the table's ranges. They agreed on EST_LATENCY, [0, 0.1] s. EST_TAU_ACC's
 * lower end is also bound to the estimator's period (2 of them), within it at the default rate. */
static void the_estimators_table_ranges_are_the_ones_it_checks(void)
{
    QZ_CHECK(table_ends_are_taken("ahrs.", NULL, ahrs_check) == 13);
    QzAhrsSettings s = qz_ahrs_flight_settings();
    s.gravity_mps2 = 9.6f; /* outside the table's range: the vehicle's check refuses it too */
    QZ_CHECK(qz_ahrs_check_settings(&s) == QZ_ERR_ARG);
    QzVehicleSettings vs = qz_vehicle_default_settings();
    QzVehicle v;
    vs.ahrs = s;
    QZ_CHECK(qz_vehicle_init(&v, &vs) == QZ_ERR_ARG);
}

static QzStatus link_check(const QzVehicleSettings *vs, const QzLinkSettings *ls)
{
    (void)vs;
    return qz_link_check_settings(ls);
}

/* The link's ranges are declared once (qz_params.h). They had no check but the table's own (no
 * module validated a QzLinkSettings), so nothing disagreed; qz_link_check_settings is that check,
 * for settings made other than by qz_params_apply. */
static void the_links_table_ranges_are_the_ones_it_checks(void)
{
    QZ_CHECK(table_ends_are_taken("link.", NULL, link_check) == 10);
    QzLinkSettings s = qz_link_default_settings();
    QZ_CHECK(qz_link_check_settings(&s) == QZ_OK);
    s.rate_hz[QZ_STREAM_HEARTBEAT] = 0.0f; /* outside the table's range: refused too */
    QZ_CHECK(qz_link_check_settings(&s) == QZ_ERR_ARG);
    s = qz_link_default_settings();
    s.failsafe_timeout_s = NAN;
    QZ_CHECK(qz_link_check_settings(&s) == QZ_ERR_ARG);
}

int main(void)
{
    QZ_RUN(the_links_table_ranges_are_the_ones_it_checks);
    QZ_RUN(the_estimators_table_ranges_are_the_ones_it_checks);
    QZ_RUN(the_vehicles_table_ranges_are_the_ones_it_checks);
    QZ_RUN(the_paper_integrators_table_ranges_are_the_ones_it_checks);
    QZ_RUN(the_mixers_table_ranges_are_the_ones_it_checks);
    QZ_RUN(the_front_ends_table_ranges_are_the_ones_it_checks);
    QZ_RUN(the_escs_table_ranges_are_the_ones_it_checks);
    QZ_RUN(the_controllers_table_ranges_are_the_ones_it_checks);
    QZ_RUN(the_supervisors_table_ranges_are_the_ones_it_checks);
    QZ_RUN(describe_is_info_without_the_default);
    QZ_RUN(every_name_is_short_unique_and_found_again);
    QZ_RUN(defaults_are_the_papers_values);
    QZ_RUN(paths_are_the_keys_quetzal_params_writes);
    QZ_RUN(default_set_flies_exactly_as_the_default_vehicle);
    QZ_RUN(set_checks_range_type_and_finiteness);
    QZ_RUN(apply_refuses_what_the_modules_refuse);
    QZ_TEST_EXIT();
}
