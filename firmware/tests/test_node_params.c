/* The parameter protocol through the node: list, read, set (accepted, rejected), the store. */
#include "qz_node_test.h"

static Bench b;

typedef struct {
    float saved[QZ_PARAMS_MAX];
    size_t saved_n;
    int saves;
    float stored[QZ_PARAMS_MAX];
    int load_result;
    bool save_fails;              /* a full disk, a worn flash page */
} Store;

static int store_load(void *ctx, float *values, size_t n)
{
    Store *s = ctx;
    for (size_t i = 0; i < n && (int)i < s->load_result; i++) {
        values[i] = s->stored[i];
    }
    return s->load_result;
}

static int store_save(void *ctx, const float *values, size_t n)
{
    Store *s = ctx;
    if (s->save_fails) {
        return -1;
    }
    memcpy(s->saved, values, n * sizeof *values);
    s->saved_n = n;
    s->saves++;
    return 0;
}

static mavlink_param_value_t value_of(const Bench *bb, const char *name)
{
    mavlink_param_value_t v;
    memset(&v, 0, sizeof v);
    v.param_index = UINT16_MAX;
    for (int k = 0; k < bb->n_frames; k++) {
        if (bb->frames[k].msgid == MAVLINK_MSG_ID_PARAM_VALUE) {
            mavlink_param_value_t p;
            mavlink_msg_param_value_decode(&bb->frames[k], &p);
            if (strncmp(p.param_id, name, 16) == 0) {
                v = p;
            }
        }
    }
    return v;
}

static void the_list_streams_every_parameter_once_within_the_tx_room(void)
{
    bench_init(&b);
    b.tx_capacity = QZ_NODE_TX_MIN_CAPACITY;
    mavlink_message_t m;
    mavlink_msg_param_request_list_pack_status(GCS_SYSID, GCS_COMPID, &b.gcs_tx, &m, NODE_SYSID, 0);
    bench_send(&b, &m);
    size_t n = qz_params_count();
    int seen[QZ_PARAMS_MAX] = {0};
    int ticks = 0, heartbeats = 0;
    for (; ticks < 40; ticks++) {
        bench_tick(&b);
        heartbeats += bench_count(&b, MAVLINK_MSG_ID_HEARTBEAT);
        for (int k = 0; k < b.n_frames; k++) {
            if (b.frames[k].msgid == MAVLINK_MSG_ID_PARAM_VALUE) {
                mavlink_param_value_t p;
                mavlink_msg_param_value_decode(&b.frames[k], &p);
                QZ_CHECK(p.param_count == n && p.param_index < n);
                if (p.param_index < n) {
                    seen[p.param_index]++;
                    QZ_CHECK_NEAR(p.param_value, b.node.params.value[p.param_index], 0.0);
                }
            }
        }
    }
    for (size_t i = 0; i < n; i++) {
        QZ_CHECK(seen[i] == 1);
    }
    QZ_CHECK(heartbeats == 4);
}

static void reads_by_name_and_by_index(void)
{
    bench_init(&b);
    mavlink_message_t m;
    char id[16] = "ESC_MIN_DUTY4", none[16] = {0}; /* the packer reads all 16 characters */
    mavlink_msg_param_request_read_pack_status(GCS_SYSID, GCS_COMPID, &b.gcs_tx, &m, NODE_SYSID, 1, id, -1);
    bench_send(&b, &m);
    int frame = qz_params_find("MIX_FRAME");
    mavlink_msg_param_request_read_pack_status(GCS_SYSID, GCS_COMPID, &b.gcs_tx, &m, NODE_SYSID, 1, none,
                                               (int16_t)frame);
    bench_send(&b, &m);
    bench_tick(&b);
    mavlink_param_value_t esc = value_of(&b, "ESC_MIN_DUTY4");
    QZ_CHECK_NEAR(esc.param_value, 6.0, 1e-6);
    QZ_CHECK(esc.param_type == MAV_PARAM_TYPE_REAL32 && esc.param_index == qz_params_find("ESC_MIN_DUTY4"));
    mavlink_param_value_t mix = value_of(&b, "MIX_FRAME");
    QZ_CHECK(mix.param_type == MAV_PARAM_TYPE_INT32 && mix.param_index == frame);
    QZ_CHECK_NEAR(mix.param_value, 0.0, 0.0); /* C-cast: the float holds the integer */
}

static void an_accepted_set_is_live_echoed_and_saved(void)
{
    Store store = {.load_result = 0};
    QzParamStore ps = {&store, store_load, store_save, NULL, NULL};
    bench_init_store(&b, &ps);
    gcs_heartbeat(&b);
    gcs_param_set(&b, "ESC_MAX_DUTY1", 10.0f);
    bench_tick(&b);
    QZ_CHECK_NEAR(value_of(&b, "ESC_MAX_DUTY1").param_value, 10.0, 0.0);
    QZ_CHECK(b.out.params_changed && store.saves == 1 && store.saved_n == qz_params_count());
    QZ_CHECK_NEAR(store.saved[qz_params_find("ESC_MAX_DUTY1")], 10.0, 0.0);
    /* Full throttle on motor 1 now reaches 10 % duty: 2 ms at 50 Hz. */
    bench_arm(&b);
    gcs_heartbeat(&b);
    gcs_manual(&b, 1000);
    bench_tick(&b);
    QZ_CHECK_NEAR(b.out.vehicle.esc.pulse_us[0], 2000.0, 0.01);
    QZ_CHECK_NEAR(b.out.vehicle.esc.pulse_us[1], 1520.0, 0.01);
}

static void a_rejected_set_echoes_the_old_value_and_says_why(void)
{
    Store store = {.load_result = 0};
    QzParamStore ps = {&store, store_load, store_save, NULL, NULL};
    bench_init_store(&b, &ps);
    const struct {
        const char *name;
        float value;
        const char *why;
    } cases[] = {{"ESC_MAX_DUTY1", 95.0f, "outside"},
                 {"ESC_MAX_DUTY1", NAN, "nan outside"},
                 {"MIX_FRAME", 0.5f, "whole number"},
                 {"ESC_MIN_DUTY2", 8.0f, "refused with the other settings"}};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        float before = b.node.params.value[qz_params_find(cases[i].name)];
        gcs_param_set(&b, cases[i].name, cases[i].value);
        bench_tick(&b);
        mavlink_param_value_t v = value_of(&b, cases[i].name);
        QZ_CHECK(v.param_index == qz_params_find(cases[i].name));
        QZ_CHECK_NEAR(v.param_value, before, 0.0);
        QZ_CHECK(bench_said(&b, cases[i].why));
    }
    gcs_param_set(&b, "NO_SUCH_THING", 1.0f);
    bench_tick(&b);
    QZ_CHECK(bench_count(&b, MAVLINK_MSG_ID_PARAM_VALUE) == 0 && bench_said(&b, "no parameter NO_SUCH_THING"));
    QZ_CHECK(store.saves == 0);
}

/* The attack's finding: in an unwritable folder the SITL echoed a PARAM_SET as if it had been
 * saved. A set the store cannot keep is now refused whole: the old value echoed, the reason said. */
static void a_set_the_store_cannot_save_is_refused_and_said(void)
{
    Store store = {.load_result = 0, .save_fails = true};
    QzParamStore ps = {&store, store_load, store_save, NULL, NULL};
    bench_init_store(&b, &ps);
    const char *names[2] = {"ESC_MAX_DUTY1", "FS_LINK_TIMEOUT"}; /* a vehicle and a link setting */
    const float values[2] = {10.0f, 2.0f};
    for (int i = 0; i < 2; i++) {
        float before = b.node.params.value[qz_params_find(names[i])];
        gcs_param_set(&b, names[i], values[i]);
        bench_tick(&b);
        QZ_CHECK_NEAR(value_of(&b, names[i]).param_value, before, 0.0);
        QZ_CHECK_NEAR(b.node.params.value[qz_params_find(names[i])], before, 0.0);
        QZ_CHECK(bench_said(&b, "not saved, the store failed"));
        QZ_CHECK(!b.out.params_changed);
    }
    QZ_CHECK_NEAR(b.node.link_settings.failsafe_timeout_s, 3.0, 0.0);
    store.save_fails = false; /* the disk has room again: the same set takes */
    gcs_param_set(&b, "FS_LINK_TIMEOUT", 2.0f);
    bench_tick(&b);
    QZ_CHECK_NEAR(b.node.link_settings.failsafe_timeout_s, 2.0, 0.0);
    QZ_CHECK(store.saves == 1);
}

static void vehicle_settings_are_frozen_while_armed_link_settings_are_not(void)
{
    bench_init(&b);
    bench_arm(&b);
    QZ_CHECK(b.out.vehicle.armed);
    gcs_heartbeat(&b);
    gcs_param_set(&b, "ESC_MAX_DUTY1", 9.0f);
    gcs_param_set(&b, "SR_ATTITUDE", 2.0f);
    bench_tick(&b);
    QZ_CHECK_NEAR(value_of(&b, "ESC_MAX_DUTY1").param_value, 7.6, 1e-6);
    QZ_CHECK(bench_said(&b, "not while armed"));
    QZ_CHECK_NEAR(value_of(&b, "SR_ATTITUDE").param_value, 2.0, 0.0);
    QZ_CHECK(b.out.vehicle.armed); /* and still flying */
}

static void stored_values_load_and_bad_ones_are_reported(void)
{
    Store store;
    memset(&store, 0, sizeof store);
    QzParams defaults;
    qz_params_defaults(&defaults);
    memcpy(store.stored, defaults.value, sizeof store.stored);
    store.stored[qz_params_find("ESC_MIN_DUTY1")] = 5.2f;   /* fine */
    store.stored[qz_params_find("ESC_MAX_DUTY3")] = 500.0f; /* out of range: ignored */
    store.stored[qz_params_find("FS_LINK_TIMEOUT")] = NAN;  /* ignored */
    store.load_result = (int)qz_params_count();
    QzParamStore ps = {&store, store_load, store_save, NULL, NULL};
    bench_init_store(&b, &ps);
    QZ_CHECK_NEAR(b.node.params.value[qz_params_find("ESC_MIN_DUTY1")], 5.2, 1e-6);
    QZ_CHECK_NEAR(b.node.vehicle.settings.esc.min_duty_pct[0], 5.2, 1e-6);
    QZ_CHECK_NEAR(b.node.params.value[qz_params_find("ESC_MAX_DUTY3")], 7.6, 1e-6);
    QZ_CHECK_NEAR(b.node.link_settings.failsafe_timeout_s, 3.0, 0.0);
    bench_tick(&b);
    QZ_CHECK(bench_said(&b, "Bad stored params: ESC_MAX_DUTY3,FS_LINK_TIMEOUT"));

    store.load_result = -1; /* a failing store: defaults, said once */
    bench_init_store(&b, &ps);
    bench_tick(&b);
    QZ_CHECK(bench_said(&b, "failed to load"));
    QZ_CHECK_NEAR(b.node.vehicle.settings.esc.min_duty_pct[0], 5.4, 1e-6);
}

int main(void)
{
    QZ_RUN(the_list_streams_every_parameter_once_within_the_tx_room);
    QZ_RUN(reads_by_name_and_by_index);
    QZ_RUN(an_accepted_set_is_live_echoed_and_saved);
    QZ_RUN(a_rejected_set_echoes_the_old_value_and_says_why);
    QZ_RUN(a_set_the_store_cannot_save_is_refused_and_said);
    QZ_RUN(vehicle_settings_are_frozen_while_armed_link_settings_are_not);
    QZ_RUN(stored_values_load_and_bad_ones_are_reported);
    QZ_TEST_EXIT();
}
