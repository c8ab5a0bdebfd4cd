/* What the node's sources share among themselves (qz_node.c, qz_node_*.c); not public. */
#ifndef QZ_NODE_PRIV_H
#define QZ_NODE_PRIV_H

#include "qz_link_priv.h"
#include "quetzal/qz_node.h"

/* MAVLink's "force" value of COMPONENT_ARM_DISARM param2. */
#define QZ_ARM_FORCE_MAGIC 21196.0f

static inline QzLinkState *qz_node_link(QzNode *node) { return qz_link_state(&node->link); }

/* The sender of a message, as the target of its reply. */
static inline QzReply qz_reply_to(const mavlink_message_t *msg, uint8_t kind)
{
    QzReply r = {kind, msg->sysid, msg->compid, 0, 0, 0, 0};
    return r;
}

/* COMMAND_LONG and COMMAND_INT reduced to one form (the commands here take no positions). */
typedef struct {
    uint16_t command;
    float param[7];
    uint8_t source_system, source_component;
} QzCommand;

/* qz_node.c: a ground heartbeat or MANUAL_CONTROL within FS_LINK_TIMEOUT. */
bool qz_node_link_ok(const QzNode *node, uint64_t time_us);

/* qz_node_rx.c: one received message, in arrival order. */
void qz_node_handle(QzNode *node, const mavlink_message_t *msg, bool authenticated, uint64_t time_us);
/* An unsigned state-changing message while signing is on: counted, and said now and then. */
void qz_node_reject_unsigned(QzNode *node, const char *what, uint64_t time_us);

/* qz_node_commands.c */
void qz_node_command(QzNode *node, const QzCommand *cmd, uint64_t time_us);
/* Stops the motors at once (disarm, no motor test, no calibration, throttle 0), saying why. */
void qz_node_kill(QzNode *node, const char *why);
/* qz_node_outputs.c: after qz_step, the motor test's output, the calibration's progress, the
 * arm ACK. */
void qz_node_after_step(QzNode *node, uint64_t time_us, QzVehicleOutputs *vo);
/* Starts a (new) still window of the gyro calibration. */
void qz_node_calibration_window(QzGyroCalibration *cal, uint64_t time_us);
/* Ends the calibration with its final COMMAND_ACK. */
void qz_node_calibration_finish(QzNode *node, uint8_t result);
/* ACK helpers shared with the other handlers. */
void qz_node_ack(QzNode *node, uint16_t command, uint8_t result, uint8_t progress, uint8_t system,
                 uint8_t component);

/* qz_node_params.c */
void qz_node_params_load(QzNode *node);
void qz_node_param_request_list(QzNode *node, const mavlink_message_t *msg);
void qz_node_param_request_read(QzNode *node, const mavlink_message_t *msg);
void qz_node_param_set(QzNode *node, const mavlink_message_t *msg, bool authenticated, uint64_t time_us);
/* Range-checked set and apply (refused while armed for vehicle settings); save: call the store.
 * QZ_ERR_ARG with the reason in *why (may be NULL) when refused, nothing changed. */
QzStatus qz_node_param_change(QzNode *node, size_t index, float value, bool save, QzText *why);

/* What the senders of one tick share. */
typedef struct {
    QzNode *n;
    QzLinkState *l;
    const QzNodeInputs *in;
    const QzNodeOutputs *out;
    QzTx *tx;
} QzTxContext;

/* qz_node_telemetry.c: packs row `row` of the message table (the streams first, in
 * QzTelemetryStream order) when tx has room; false when it has not. */
bool qz_node_send_row(QzTxContext *c, size_t row);
/* The same by message id (true, nothing sent, for an id not in the table). */
bool qz_node_send_by_id(QzTxContext *c, uint32_t msgid);

/* qz_node_tx.c: this tick's frames: heartbeat when due, replies, texts, the parameter list,
 * telemetry, in that priority, as far as tx has room. */
void qz_node_transmit(QzNode *node, const QzNodeInputs *in, const QzNodeOutputs *out, QzTx *tx);
/* MAV_STATE for HEARTBEAT. */
uint8_t qz_node_system_status(const QzNode *node, const QzNodeOutputs *out);
/* Whether a message id is one REQUEST_MESSAGE can ask for. */
bool qz_node_can_send(uint32_t msgid);

#endif
