/*
 * Software in the loop, stepped from outside: the same plant, IMU and firmware
 * as the lockstep runner (qs_run), but the firmware is the whole application
 * (qz_node: vehicle tick + MAVLink link + parameters + failsafe) and the ground
 * station is real: its bytes come in through qs_sitl_advance and the node's
 * bytes go out. The SITL process (python/quetzal/sitl) paces the calls to the
 * wall clock and moves the bytes over UDP or a pseudo-terminal.
 *
 * A scenario's script still plays its disturbances (force, torque, motor
 * efficiency, sensor faults, temperature); its arm and throttle commands are
 * ignored: the ground station gives those.
 */
#ifndef QS_SITL_H
#define QS_SITL_H

#include <stddef.h>
#include <stdint.h>

#include "quetzal/qz_node.h"
#include "qs_imu.h"
#include "qs_plant.h"
#include "qs_run.h"

typedef struct {
    QsPlant plant;
    QsImu imu;
    QzNode node;
    QsScript script;
    const QsCommand *commands;    /* the scenario's script (caller-owned, outlives the SITL) */
    size_t n_commands;
    uint64_t ticks;               /* firmware ticks run so far */
    double t_s;                   /* time of the next tick, s from the start */
    double dt_s;                  /* tick period, from the node's IMU rate parameter */
    QzNodeOutputs last;           /* the last tick's outputs */
} QsSitl;

/*
 * Starts from a scenario (its plant, IMU, seed and script; its firmware settings and duration
 * are not used: the node's parameters are the firmware's settings). store may be NULL.
 * 0, or -1 with a one-line reason in err.
 */
int qs_sitl_init(QsSitl *sitl, const QsScenario *scenario, const QzParamStore *store,
                 uint8_t system_id, char *err, size_t err_len);

/* What the ground sent since the last call, as the transport delivered it (qz_node.h): the
 * bytes of a stream (a serial line) and/or whole datagrams (UDP). */
typedef struct {
    const uint8_t *stream;
    size_t stream_len;
    const QzDatagram *datagrams;
    size_t n_datagrams;
} QsSitlRx;

/*
 * Runs firmware ticks (and the plant between them) while the next tick is due at or before
 * until_s and tx has room for a tick's bytes (QZ_NODE_TX_MIN_CAPACITY). What rx holds (may be
 * NULL) goes to the first tick. Returns the number of ticks run; *tx_len is the number of bytes
 * written to tx.
 */
size_t qs_sitl_advance(QsSitl *sitl, double until_s, const QsSitlRx *rx, uint8_t *tx, size_t tx_capacity,
                       size_t *tx_len);

#endif
