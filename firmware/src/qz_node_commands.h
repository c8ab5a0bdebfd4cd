/* COMMAND_LONG / COMMAND_INT (qz_node_commands.c). Private to the core. */
#ifndef QZ_NODE_COMMANDS_H
#define QZ_NODE_COMMANDS_H

#include <stdint.h>

#include "qz_node_reply.h"

/* COMMAND_LONG and COMMAND_INT reduced to one form (the commands here take no positions). */
typedef struct {
    uint16_t command;
    float param[7];
    uint8_t source_system, source_component;
} QzCommand;

/* An authenticated command addressed to us: acted on, and ACKed. */
void qz_node_command(QzNode *node, const QzCommand *cmd, uint64_t time_us);

#endif
