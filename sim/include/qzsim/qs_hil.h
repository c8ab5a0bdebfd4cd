/*
 * Hardware in the loop, the simulator's half: a scenario's plant, IMU and disturbance script,
 * stepped one firmware tick at a time by whoever carries the frames to and from the board
 * (python/quetzal/hil: QEMU's emulated board over its UART1; a real board over a real UART). The
 * board runs the firmware; this side never sees it, only the ESC pulses it answers each tick
 * with, as a real ESC does.
 *
 * The order per tick is qs_run's: the sensors of tick k are sampled from the plant at t_k (and
 * the script's disturbances due by t_k applied), the board steps on them, its pulses drive the
 * plant (latched at the ESCs' next frame) and the plant advances to t_k+1. So a board running
 * the same core as the host flies the run qs_run flies, but for the float arithmetic of its CPU
 * and the ground commands coming over the link instead of from the script (whose arm, throttle,
 * mode and stick commands are ignored here, as in qs_sitl).
 */
#ifndef QS_HIL_H
#define QS_HIL_H

#include <stddef.h>
#include <stdint.h>

#include "quetzal/qz_esc.h"
#include "qs_imu.h"
#include "qs_plant.h"
#include "qs_run.h"

typedef struct {
    QsPlant plant;
    QsImu imu;
    QsScript script;
    const QsCommand *commands;    /* the scenario's script (caller-owned, outlives the HIL) */
    size_t n_commands;
    QzEscSettings esc;            /* the board's ESC settings (the scenario's [firmware.esc]) */
    double dt_s;                  /* tick period, 1 / the scenario's [firmware] rate_hz */
    uint64_t ticks;               /* ticks stepped so far: the next sensor frame is for this one */
    double t_s;                   /* time of that tick, s from the start */
    uint64_t time_us;             /* the same, rounded to microseconds as qs_run's firmware sees it */
    QsImuSample sample;           /* the sensors of that tick (battery: plant.s.vbat_v, ibat_a) */
} QsHil;

/*
 * Starts from a scenario (its plant, IMU, seed, disturbance script, [firmware] rate_hz and ESC
 * settings: the board must fly with the same ones) and samples the sensors of tick 0.
 * 0, or -1 with a one-line reason in err.
 */
int qs_hil_init(QsHil *hil, const QsScenario *scenario, char *err, size_t err_len);

/*
 * The board's answer to the current tick: its four ESC pulse widths, us (QzEscOutput.pulse_us).
 * Drives the plant with them for one tick, plays the script and samples the next tick's sensors.
 * -1 with a one-line reason, nothing stepped, for a pulse that is not finite or not in
 * [0, 100000) us (a frame that passed its checksum but is not an ESC's pulse).
 */
int qs_hil_step(QsHil *hil, const float pulse_us[4], char *err, size_t err_len);

#endif
