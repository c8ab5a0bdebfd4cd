/* The timed script of a scenario (QsCommand), played the same way by the lockstep
 * runner (qs_run) and the wall-clock SITL stepper (qs_sitl). */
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

/* Microseconds of a time in seconds, 0 <= t < 2^52 us, rounded half up (no library call:
 * x minus its truncation is exact in that range). */
uint64_t qs_round_us(double t_s);

#endif
