/* The parameter protocol and the store (qz_node_params.c). Private to the core. */
#ifndef QZ_NODE_PARAMS_H
#define QZ_NODE_PARAMS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "qz_node_reply.h"

/* The store's saved set, loaded at init (bad values named in a STATUSTEXT). */
void qz_node_params_load(QzNode *node);
void qz_node_param_request_list(QzNode *node, const mavlink_message_t *msg);
void qz_node_param_request_read(QzNode *node, const mavlink_message_t *msg);
void qz_node_param_set(QzNode *node, const mavlink_message_t *msg, bool authenticated, uint64_t time_us);
/* Range-checked set and apply (refused while armed for vehicle settings); save: to the store
 * first, refused when it fails. QZ_ERR_ARG with the reason in *why (may be NULL) when refused,
 * nothing changed. */
QzStatus qz_node_param_change(QzNode *node, size_t index, float value, bool save, QzText *why);

#endif
