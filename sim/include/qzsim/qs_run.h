/*
 * Firmware in the loop, lockstep: the real core tick (qz_step) runs against the
 * plant at its own rate, the plant is stepped between ticks, and a timed script of
 * commands and disturbances plays out. A whole run is one C call (qs_run), or the
 * same run in pieces (qs_run_start, then qs_run_advance until no tick is left), so
 * that a caller can stop a long run between pieces. The same seed gives the same
 * run, bit for bit, however it is cut.
 *
 * Each firmware tick at t_k: the IMU is sampled from the plant's state at t_k,
 * the ground station's latest command (arm, throttle) goes in with the counts,
 * qz_step runs, its ESC duty goes to the plant (which latches it at the ESC's
 * next frame), and the plant advances to t_k+1.
 */
#ifndef QS_RUN_H
#define QS_RUN_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "quetzal/qz_vehicle.h"
#include "qs_imu.h"
#include "qs_plant.h"

typedef enum {
    QS_CMD_ARM = 0,             /* value[0] != 0: arm request on, 0: off (the paper's on/off) */
    QS_CMD_THROTTLE = 1,        /* value[0]: speed command 0..1 to all motors */
    QS_CMD_FORCE = 2,           /* value[0..2]: extra force, N, NED, for duration_s */
    QS_CMD_TORQUE = 3,          /* value[0..2]: extra torque, N*m, body, for duration_s */
    QS_CMD_MOTOR_EFFICIENCY = 4,/* index: motor 0..3; value[0]: efficiency 0..1 from now on */
    QS_CMD_SENSOR_FAULT = 5,    /* index: sensor*3 + axis (gyro 0-2, acc 3-5); value[0]: QsFault */
    QS_CMD_TEMPERATURE = 6,     /* value[0]: IMU temperature, deg C, from now on */
    QS_CMD_MODE = 7,            /* index: QzFlightMode from now on */
    QS_CMD_STICKS = 8           /* value[0..2]: roll, pitch, yaw sticks in [-1, 1] from now on */
} QsCommandKind;

typedef struct {
    double t_s;
    QsCommandKind kind;
    int index;
    double value[3];
    double duration_s;
} QsCommand;

typedef struct {
    QsPlant plant;                /* initialised by the caller with qs_plant_init */
    QsImuParams imu;
    uint64_t seed;
    QzVehicleSettings firmware;
    double firmware_rate_hz;      /* tick rate; the IMU is sampled once per tick */
    double duration_s;
    double log_rate_hz;           /* log decimation: one row every 1/log_rate_hz (<= firmware rate) */
    const QsCommand *commands;    /* sorted by t_s */
    size_t n_commands;
} QsScenario;

/* Where the script stands during a run: the ground station's commands (arm, throttle) and the
 * disturbances being applied. */
typedef struct {
    size_t next;                  /* next command to play */
    bool arm;
    double throttle;
    uint8_t mode;                 /* QzFlightMode */
    double stick[3];              /* roll, pitch, yaw sticks */
    double force_until_s, torque_until_s;
    double force_ned[3], torque_body[3];
} QsScript;

/* Caller-owned arrays, each with room for `capacity` rows; qs_run fills `count` of them.
 * Any pointer may be NULL to skip that field. Shapes are rows x columns, row-major. */
typedef struct {
    size_t capacity;
    size_t count;
    double *t;          /* (N)    s */
    double *pos;        /* (N,3)  m, NED */
    double *vel;        /* (N,3)  m/s, NED */
    double *q;          /* (N,4)  true body-to-NED */
    double *omega;      /* (N,3)  rad/s, body */
    double *q_est;      /* (N,4)  firmware estimate */
    double *euler_est;  /* (N,3)  firmware estimate, [psi, theta, phi], rad */
    uint16_t *gyro_raw; /* (N,3)  ADC counts */
    uint16_t *acc_raw;  /* (N,3)  ADC counts */
    double *motor_w;    /* (N,4)  rad/s */
    double *esc_duty;   /* (N,4)  % latched by the ESCs */
    double *vbat;       /* (N)    V */
    double *ibat;       /* (N)    A */
    double *soc;        /* (N)    0..1 */
    double *table_rate; /* (N)    rad/s, rate-table set-ups */
    double *table_setpoint; /* (N) rad/s */
    uint8_t *armed;     /* (N)    firmware armed flag */
    /* What happened since the previous row, so no one-tick event is lost when a row stands for
     * several ticks (log_rate_hz below the firmware rate): */
    uint32_t *fw_flags; /* (N)    QzVehicleFlags of those ticks, OR-ed */
    uint32_t *sup_events; /* (N)  QzSupervisorEvent bits of those ticks, OR-ed */
    int8_t *failsafe;   /* (N)    the last QzFailsafe that acted in them, -1: none */
    int8_t *refused_check; /* (N) the last QzArmCheck that refused an arm in them, -1: none */
    uint8_t *flight_mode; /* (N)  the QzFlightMode this tick flew */
} QsLog;

/* Rows a log needs for a scenario. */
size_t qs_log_rows(const QsScenario *scenario);

/* Firmware ticks a run takes: k = 0 .. floor(duration * rate), so this is that plus one (0 for a
 * scenario whose rate or duration is not positive). */
size_t qs_run_ticks(const QsScenario *scenario);

/* The supervisor's and the vehicle's events since the previous log row (carried across pieces). */
typedef struct {
    uint32_t flags;               /* QzVehicleFlags, OR-ed */
    uint32_t events;              /* QzSupervisorEvent bits, OR-ed */
    int8_t failsafe;              /* the last QzFailsafe that acted, -1: none */
    int8_t refused_check;         /* the last QzArmCheck that refused an arm, -1: none */
} QsRunEvents;

/* A run in progress, owned by the caller: what qs_run_advance needs to go on where it stopped.
 * qs_run_start fills it; the scenario and the log it points at must outlive it, and the
 * scenario's plant is stepped in place. */
typedef struct {
    QsScenario *scenario;
    QsLog *log;
    QzVehicle fw;
    QsImu imu;
    QsScript script;
    QsRunEvents pending;          /* events not yet in a log row */
    double dt_s;                  /* tick period, s */
    double t0_s;                  /* the plant's clock at the start, s */
    size_t ticks;                 /* ticks in the run (qs_run_ticks) */
    size_t next;                  /* the next tick to run, 0 .. ticks */
    size_t every;                 /* one log row every `every` ticks */
    size_t until_log;             /* ticks until the next row */
} QsRun;

/*
 * Checks the scenario and sets up the run (firmware, IMU, script) without ticking. Returns 0, or
 * -1 with a one-line reason in err (bad rates, firmware settings the core refuses, a log too
 * small, unsorted commands); nothing is run then.
 */
int qs_run_start(QsRun *run, QsScenario *scenario, QsLog *log, char *err, size_t err_len);

/*
 * Runs at most max_ticks more firmware ticks (each with its IMU sample, log row when due and
 * the plant's step to the next tick) and sets log->count. Returns the ticks still to run: 0 when
 * the run is complete. Cutting a run into pieces changes nothing in it: any sequence of calls
 * gives the log one qs_run call gives.
 */
size_t qs_run_advance(QsRun *run, size_t max_ticks);

/*
 * Runs the scenario to the end (qs_run_start, then qs_run_advance of every tick). Returns 0,
 * or -1 with a one-line reason in err as qs_run_start.
 */
int qs_run(QsScenario *scenario, QsLog *log, char *err, size_t err_len);

#endif
