/*
 * The parameter protocol (PARAM_REQUEST_LIST / READ / SET -> PARAM_VALUE) and the store.
 *
 * A set goes through the same checks as a stored set: the table's range and type, then the
 * modules' own init on the whole set (qz_params_apply), so no combination the vehicle would refuse
 * is ever live. Vehicle settings change only while disarmed (the vehicle is re-initialised with
 * them, which restarts the estimator); link settings (failsafe, rates) change at any time.
 */
#include "qz_node_params.h"

#include <string.h>

static bool is_link_param(const QzParamInfo *info) { return strncmp(info->path, "link.", 5) == 0; }

typedef enum { COMMIT_OK, COMMIT_REFUSED, COMMIT_NOT_SAVED } Commit;

/* Makes a checked candidate set live; save: first hand it to the store, and when the store fails
 * change nothing, so that a ground station is never told a value took that a restart would lose. */
static Commit commit(QzNode *n, const QzParams *cand, bool vehicle_changed, bool save)
{
    QzVehicleSettings vs;
    QzLinkSettings ls;
    if (qz_params_apply(cand, &vs, &ls) != QZ_OK) { /* the modules' own checks too: init cannot refuse it below */
        return COMMIT_REFUSED;
    }
    if (save && n->store.save != NULL && n->store.save(n->store.ctx, cand->value, qz_params_count()) != 0) {
        return COMMIT_NOT_SAVED;
    }
    if (vehicle_changed && qz_vehicle_init(&n->vehicle, &vs) != QZ_OK) {
        return COMMIT_REFUSED; /* not reached: qz_params_apply ran the same init */
    }
    n->params = *cand;
    n->link_settings = ls;
    qz_node_link(n)->params_changed = true; /* also what makes qz_node_tx.c re-derive the SR_* periods */
    return COMMIT_OK;
}

QzStatus qz_node_param_change(QzNode *n, size_t index, float value, bool save, QzText *why)
{
    QzParamInfo info;
    QzText scratch;
    why = why != NULL ? why : &scratch;
    qz_text_init(why);
    if (qz_params_describe(index, &info) != QZ_OK) {
        qz_text_str(why, "Params: no such index");
        return QZ_ERR_ARG;
    }
    qz_text_str(why, info.name);
    bool vehicle = !is_link_param(&info);
    if (vehicle && (n->vehicle.armed || n->arm_request)) {
        qz_text_str(why, ": not while armed");
        return QZ_ERR_ARG;
    }
    QzParams cand = n->params;
    if (qz_params_set(&cand, index, value) != QZ_OK) {
        if (info.type == QZ_PARAM_INT32 && value >= info.min_value && value <= info.max_value) {
            qz_text_str(why, ": must be a whole number");
        } else {
            qz_text_str(why, ": ");
            qz_text_fixed(why, value, 3);
            qz_text_str(why, " outside ");
            qz_text_fixed(why, info.min_value, 3);
            qz_text_str(why, "..");
            qz_text_fixed(why, info.max_value, 3);
        }
        return QZ_ERR_ARG;
    }
    Commit c = commit(n, &cand, vehicle, save);
    if (c != COMMIT_OK) {
        qz_text_str(why, c == COMMIT_NOT_SAVED ? ": not saved, the store failed" : ": refused with the other settings");
        return QZ_ERR_ARG;
    }
    return QZ_OK;
}

void qz_node_params_load(QzNode *n)
{
    if (n->store.load == NULL) {
        return;
    }
    QzLinkState *l = qz_node_link(n);
    float values[QZ_PARAMS_MAX];
    size_t count = qz_params_count();
    /* Prefilled with the live (default) set, so a by-name store (qz_params_image_read) that leaves
     * the parameters its saved set lacks alone returns count and still loads a whole, right set. */
    memcpy(values, n->params.value, count * sizeof *values);
    int got = n->store.load(n->store.ctx, values, count);
    if (got < 0) {
        qz_link_text(l, MAV_SEVERITY_WARNING, "Params: the store failed to load; defaults in use");
        return;
    }
    size_t loaded = (size_t)got < count ? (size_t)got : count;
    QzParams cand = n->params;
    int bad = 0;
    QzText t;
    qz_text_init(&t);
    for (size_t i = 0; i < loaded; i++) {
        if (qz_params_set(&cand, i, values[i]) != QZ_OK) {
            QzParamInfo info;
            qz_params_describe(i, &info);
            qz_text_str(&t, bad == 0 ? " " : ",");
            qz_text_str(&t, info.name);
            bad++;
        }
    }
    if (loaded > 0u && commit(n, &cand, true, false) != COMMIT_OK) {
        qz_link_text(l, MAV_SEVERITY_WARNING, "Params: stored set refused by the modules; defaults in use");
        return;
    }
    if (bad > 0) {
        QzText msg;
        qz_text_init(&msg);
        qz_text_str(&msg, "Bad stored params:"); /* the names as far as 50 characters go */
        qz_text_str(&msg, t.s);
        qz_link_text(l, MAV_SEVERITY_WARNING, msg.s);
    }
    l->params_changed = false;
}

static void send_value(QzNode *n, const mavlink_message_t *to, size_t index)
{
    QzReply r = qz_reply_to(to, QZ_REPLY_PARAM_VALUE);
    r.c = (uint16_t)index;
    qz_link_reply(qz_node_link(n), &r);
}

void qz_node_param_request_list(QzNode *n, const mavlink_message_t *msg)
{
    mavlink_param_request_list_t m;
    mavlink_msg_param_request_list_decode(msg, &m);
    if (!qz_node_for_us(n, m.target_system, m.target_component)) {
        return;
    }
    /* Streamed by qz_node_tx.c from index 0 as room allows; a new request restarts it. */
    QzLinkState *l = qz_node_link(n);
    l->param_list_next = 0;
    l->param_list_system = msg->sysid;
    l->param_list_component = msg->compid;
}

/* param_id: 16 characters, NUL-terminated only when shorter. */
static int find(const char id[16])
{
    char name[QZ_PARAM_NAME_LEN + 1];
    memcpy(name, id, QZ_PARAM_NAME_LEN);
    name[QZ_PARAM_NAME_LEN] = '\0';
    return qz_params_find(name);
}

void qz_node_param_request_read(QzNode *n, const mavlink_message_t *msg)
{
    mavlink_param_request_read_t m;
    mavlink_msg_param_request_read_decode(msg, &m);
    if (!qz_node_for_us(n, m.target_system, m.target_component)) {
        return;
    }
    int index = m.param_index >= 0 ? m.param_index : find(m.param_id);
    if (index >= 0 && (size_t)index < qz_params_count()) {
        send_value(n, msg, (size_t)index);
    }
}

void qz_node_param_set(QzNode *n, const mavlink_message_t *msg, bool authenticated, uint64_t time_us)
{
    mavlink_param_set_t m;
    mavlink_msg_param_set_decode(msg, &m);
    if (!qz_node_for_us(n, m.target_system, m.target_component)) {
        return;
    }
    int index = find(m.param_id);
    if (index < 0) {
        QzText t;
        qz_text_init(&t);
        qz_text_str(&t, "Params: no parameter ");
        char name[QZ_PARAM_NAME_LEN + 1];
        memcpy(name, m.param_id, QZ_PARAM_NAME_LEN);
        name[QZ_PARAM_NAME_LEN] = '\0';
        qz_text_str(&t, name);
        qz_link_notice(qz_node_link(n), MAV_SEVERITY_WARNING, t.s); /* anyone may ask: rate-limited */
        return;
    }
    if (!authenticated) {
        qz_node_reject_unsigned(n, "PARAM_SET", time_us);
    } else {
        qz_node_link(n)->sign_save_soon = true;
        QzText why;
        if (qz_node_param_change(n, (size_t)index, m.param_value, true, &why) != QZ_OK) {
            qz_link_text(qz_node_link(n), MAV_SEVERITY_WARNING, why.s);
        }
    }
    /* Accepted or not, the value as it now stands: a rejected set sees the old value echoed. */
    send_value(n, msg, (size_t)index);
}
