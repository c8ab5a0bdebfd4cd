/* The timed script of a scenario (QsCommand), played the same way by the lockstep
 * runner (qs_run), the wall-clock SITL stepper (qs_sitl) and the HIL stepper (qs_hil); and the
 * plant and IMU set-up the two steppers share. */
#ifndef QS_SCRIPT_H
#define QS_SCRIPT_H

#include <stddef.h>
#include <stdint.h>

#include "qzsim/qs_run.h"

/* Checks a command list: times finite, >= 0 and ascending, kinds and indices valid.
 * 0, or -1 with a one-line reason in err. */
int qs_script_check(const QsCommand *commands, size_t n, char *err, size_t err_len);

void qs_script_start(QsScript *st);

/* Plays every command due by time t (s from the start of the run) and applies the
 * external force and torque that are active at t to the plant. */
void qs_script_play(QsScript *st, const QsCommand *commands, size_t n, double t, QsPlant *plant,
                    QsImu *imu);

/* The scenario's plant and IMU as a firmware ticking at rate_hz with these ESC settings drives and
 * reads them (qs_sitl, qs_hil): the plant's ESCs latch at the frame rate those settings give (the
 * scenario's plant may have been set up for another, so it is re-derived then), and the IMU is
 * sampled once per tick. 0, or -1 with a one-line reason in err. */
int qs_script_rig(const QsScenario *sc, const QzEscSettings *esc, double rate_hz, QsPlant *plant, QsImu *imu,
                  char *err, size_t err_len);

/* Microseconds of a time in seconds, 0 <= t < 2^52 us, rounded half up (no library call:
 * x minus its truncation is exact in that range). */
uint64_t qs_round_us(double t_s);

#endif
