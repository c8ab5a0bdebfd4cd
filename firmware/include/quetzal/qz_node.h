/*
 * The firmware application: what a board's main loop (or the SITL process)
 * runs once per IMU sample. It wraps the vehicle tick (qz_step) with the
 * ground link (MAVLink 2: telemetry, parameters, commands, manual control),
 * the parameter set; the vehicle's supervisor acts on link loss, which the node measures.
 *
 *   bytes from the radio ──► qz_link (parse, signing) ──► commands / params / sticks
 *                                                              │
 *   ADC counts, time ─────────────────────────────────────► qz_step ──► ESC pulses
 *                                                              │
 *   bytes to the radio ◄── qz_link (telemetry at parameter rates, ACKs, PARAM_VALUE)
 *
 * The port owns the QzNode, moves bytes between the radio and the node, and
 * provides the parameter store (flash on a board, a file in the SITL).
 * Nothing here reads a clock: time comes in with each tick.
 */
#ifndef QZ_NODE_H
#define QZ_NODE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "qz_params.h"
#include "qz_link.h"
#include "qz_status.h"
#include "qz_vehicle.h"

/* Room a port gives qz_node_step for the bytes of one tick (the node never writes more; what
 * does not fit waits for the next tick, telemetry first, replies never dropped). */
#define QZ_NODE_TX_MIN_CAPACITY 512

/* HEARTBEAT custom_mode values. */
typedef enum {
    QZ_MODE_OPEN_LOOP = 0,        /* the paper's stand test: MANUAL_CONTROL throttle to all motors */
    QZ_MODE_MOTOR_TEST = 1,       /* DO_MOTOR_TEST running (disarmed, one motor) */
    QZ_MODE_CALIBRATING = 2       /* PREFLIGHT_CALIBRATION: gyro bias at rest */
} QzNodeMode;

/* PREFLIGHT_CALIBRATION's gyro bias at rest: readings averaged over a still window, retried a
 * few times when the vehicle moves (the window and the stillness limits: docs/link.md). */
typedef struct {
    uint8_t attempt;              /* windows started so far */
    uint8_t requester_system;     /* who asked: the final COMMAND_ACK goes there */
    uint8_t requester_component;
    uint64_t window_start_us;
    uint32_t samples;
    float sum_reading[3];         /* gyro readings, reading units */
    /* stillness: sums of deviations from the window's first sample (no cancellation in float) */
    float rate_ref[3], rate_sum[3], rate_sq[3]; /* calibrated rates, rad/s */
    float acc_ref[3], acc_sum[3], acc_sq[3];    /* specific force, m/s^2 */
} QzGyroCalibration;

/* One datagram as received (UDP): every frame in it is whole, none continues in the next. */
typedef struct {
    const uint8_t *data;
    size_t len;
} QzDatagram;

/*
 * What came from the ground comes in one of two shapes, as the transport delivers it: the bytes
 * of a byte stream (serial radio, TCP), whose frames may be cut anywhere between ticks, or whole
 * datagrams (UDP), parsed one by one so that one sender's garbage cannot reach into another's
 * frames. A port gives one of the two; with both, the stream's bytes are read first. Either way a
 * frame that fails a check is skipped and the bytes after its start are scanned again
 * (docs/link.md, "Framing").
 */
typedef struct {
    uint64_t time_us;             /* time of this IMU sample, strictly increasing */
    uint16_t gyro_counts[3];
    uint16_t acc_counts[3];
    float battery_v;              /* measured pack voltage, V; not finite or <= 0: unknown */
    float battery_a;              /* measured pack current, A; not finite: unknown */
    const uint8_t *rx;            /* stream bytes received from the ground since the last tick (may be NULL) */
    size_t rx_len;
    const QzDatagram *rx_datagrams; /* datagrams received since the last tick, in order (may be NULL) */
    size_t rx_datagram_count;
    uint8_t *tx;                  /* where the node writes the bytes to send this tick */
    size_t tx_capacity;           /* >= QZ_NODE_TX_MIN_CAPACITY */
} QzNodeInputs;

typedef struct {
    QzVehicleOutputs vehicle;     /* this tick's vehicle outputs (ESC pulses to apply) */
    size_t tx_len;                /* bytes written to in->tx */
    bool link_ok;                 /* a ground heartbeat or MANUAL_CONTROL within the failsafe time */
    bool failsafe;                /* a supervisor failsafe acted this tick (vehicle.supervisor.failsafe) */
    bool params_changed;          /* a parameter changed this tick (the store has been called) */
    uint32_t custom_mode;         /* reported in HEARTBEAT */
} QzNodeOutputs;

typedef struct {
    QzParams params;              /* the parameter set; vehicle settings are derived from it */
    QzVehicle vehicle;
    QzParamStore store;           /* the port's persistence; zeroed: parameters are not persisted */
    /* ground commands as they stand after the last tick */
    bool arm_request;
    float throttle;
    uint64_t last_ground_us;      /* last heartbeat or MANUAL_CONTROL from the ground */
    bool has_ground;
    uint64_t last_command_us;     /* last MANUAL_CONTROL (the pilot's command stream) */
    bool has_command;
    bool command_expected;        /* armed, and the stream was flowing at some point since arming */
    bool motor_test_request;      /* DO_MOTOR_TEST accepted: passed to the next vehicle tick, whose
                                     supervisor caps and times it (throttle 0 stops a running one) */
    int8_t motor_test_motor;      /* 0..3 */
    float motor_test_throttle;    /* [0, 1] as asked */
    float motor_test_s;           /* as asked */
    bool kill_request;            /* a kill for the next vehicle tick */
    bool gyro_calibrated;         /* PREFLIGHT_CALIBRATION succeeded since boot */
    bool calibrate_gyro_pending;  /* PREFLIGHT_CALIBRATION accepted; run at rest */
    /* added with the link (qz_node*.c) */
    QzLinkSettings link_settings; /* derived from params with the vehicle settings */
    QzGyroCalibration gyro_cal;   /* while calibrate_gyro_pending */
    float stick_x, stick_y, stick_r; /* MANUAL_CONTROL x, y, r in [-1, 1], for the attitude controller */
    uint8_t flight_mode;          /* QzFlightMode set by MAV_CMD_DO_SET_MODE (OPEN_LOOP at boot) */
    uint64_t boot_us;             /* time of the first tick (time_boot_ms counts from it) */
    bool has_boot;
    bool was_armed;               /* armed after the previous tick (arm/disarm STATUSTEXT) */
    bool arm_ack_pending;         /* an accepted arm request: ACKed after qz_step tried it */
    uint8_t arm_ack_system, arm_ack_component;
    uint32_t last_flags;          /* QzVehicleFlags of the previous tick (arming checks) */
    int8_t arm_blocker_said;      /* the pre-arm check last named in a STATUSTEXT (-1 ready; -2 none yet) */
    uint64_t arm_blocker_said_us; /* ... and when */
    /* The link's kilobytes last: ahead of the node's own fields they would put those beyond the
     * Cortex-M4's 12-bit load offsets from the node, an extra instruction at each access. */
    QzLink link;
} QzNode;

/*
 * Starts from the default parameter set (qz_params_defaults), then asks the store
 * (when given) for the saved values; values the store returns that are out of range
 * are ignored and reported through a STATUSTEXT on the first tick.
 * QZ_ERR_ARG when node is NULL or the resulting settings are refused.
 */
QzStatus qz_node_init(QzNode *node, const QzParamStore *store, uint8_t system_id);

/*
 * One tick: parses in->rx, handles what came in (in arrival order), runs the
 * link presence, runs qz_step with the resulting commands, writes the due
 * telemetry and replies to in->tx. Always fills *out with safe outputs.
 * QZ_ERR_ARG (outputs safe, nothing sent) for NULL pointers or a tx buffer
 * smaller than QZ_NODE_TX_MIN_CAPACITY.
 */
QzStatus qz_node_step(QzNode *node, const QzNodeInputs *in, QzNodeOutputs *out);

/* The link's counters (rejected unsigned / replayed messages among them). QZ_ERR_ARG for NULL. */
QzStatus qz_node_link_stats(const QzNode *node, QzLinkStats *stats);

/*
 * Installs a 32-byte MAVLink 2 signing key (NULL: signing off); from then on state-changing
 * messages (commands, parameter sets, manual control) must be signed with it, and outgoing ones
 * are signed. timestamp_10us: MAVLink's signing time now, 10 us units since 2015-01-01 00:00 UTC
 * (0 on a board without a clock); the node advances it with the tick time.
 * The newest timestamp accepted survives restarts through the store (QzParamStore's
 * load_sign_time / save_sign_time): nothing at or before it is accepted after boot, so a frame
 * captured before a restart cannot be replayed after it. The node saves it after the first frame
 * accepted, then at most once a second after a signed command or parameter set and every
 * QZ_NODE_SIGN_SAVE_S while others arrive.
 * QZ_ERR_ARG (signing unchanged) for a NULL node or a weak key: all 32 bytes the same, all zero
 * among them.
 */
QzStatus qz_node_set_signing_key(QzNode *node, const uint8_t *key32, uint64_t timestamp_10us);
#define QZ_NODE_SIGN_SAVE_S 10

#endif
