/*
 * ESC output: a pulse per motor per frame, in one of three protocols.
 *
 * A servo-protocol ESC reads the pulse width: the paper's run at 50 Hz with a
 * nominal 5 % (1.0 ms, stop) to 10 % (2.0 ms, full) duty. Each motor has its
 * own calibrated range (Table 2): throttle 0 maps to min_duty_pct (the lowest
 * duty that drives the motor), throttle 1 to max_duty_pct, linearly. Disarmed,
 * or for a non-finite throttle, the output is always the stop pulse
 * stop_duty_pct.
 *
 * Protocols (QzEscProtocol):
 *   QZ_ESC_PWM         frames at rate_hz; the pulse is duty % of that frame (the
 *                      paper's 50 Hz: 5 % = 1.0 ms). This is the behaviour of old.
 *   QZ_ESC_PWM400      frames at 400 Hz; the duty settings keep their meaning as %
 *                      of the 50 Hz reference frame (20 ms), so the pulses are the
 *                      same 1-2 ms widths: pulse_us = duty_pct * 200 us.
 *   QZ_ESC_ONESHOT125  the same widths divided by 8 (125-250 us for 5-10 %), one
 *                      frame at oneshot_rate_hz, or per control tick when it is 0
 *                      (then qz_esc_output_at needs the loop rate).
 * In every protocol duty_pct in the output is the duty of the frame actually sent.
 */
#ifndef QZ_ESC_H
#define QZ_ESC_H

#include <stdbool.h>
#include <stdint.h>
#include "qz_mixer.h"
#include "qz_status.h"

typedef enum {
    QZ_ESC_PWM = 0,
    QZ_ESC_PWM400 = 1,
    QZ_ESC_ONESHOT125 = 2
} QzEscProtocol;

/* The range of each setting, declared once: qz_esc_check_settings checks against these, and the
 * parameter table (qz_params.c) offers the same bounds to the ground station. Each duty is also
 * bound to the others (stop <= min < max) and to its frame (QZ_ESC_DUTY_MAX_PCT of it at most, the
 * rest the gap the ESC needs to see the pulse end). A OneShot125 rate of 0 is one frame per tick. */
#define QZ_ESC_RATE_MIN_HZ 1.0f
#define QZ_ESC_RATE_MAX_HZ 500.0f
#define QZ_ESC_ONESHOT_RATE_MIN_HZ 1.0f
#define QZ_ESC_ONESHOT_RATE_MAX_HZ 4000.0f
#define QZ_ESC_DUTY_MIN_PCT 0.1f
#define QZ_ESC_DUTY_MAX_PCT 90.0f

typedef struct {
    float rate_hz;                        /* QZ_ESC_PWM frame rate, Hz; the paper: 50. Range [1, 500] */
    /* Pulses as duty %: of the QZ_ESC_PWM frame, or of the 20 ms reference for the others */
    float stop_duty_pct;                  /* disarmed pulse, %; nominal 5 */
    float min_duty_pct[QZ_MOTOR_COUNT];   /* armed, throttle 0, % */
    float max_duty_pct[QZ_MOTOR_COUNT];   /* throttle 1, % */
    QzEscProtocol protocol;               /* QZ_ESC_PWM by default */
    float oneshot_rate_hz;                /* QZ_ESC_ONESHOT125 frames, Hz: 0 (one per tick), [1, 4000] */
} QzEscSettings;

typedef struct {
    float duty_pct[QZ_MOTOR_COUNT];       /* duty cycle, % */
    float pulse_us[QZ_MOTOR_COUNT];       /* pulse width, microseconds */
    uint32_t compare[QZ_MOTOR_COUNT];     /* timer compare value at the given timer clock */
    uint32_t period_counts;               /* timer counts per frame */
    float frame_rate_hz;                  /* frames per second actually sent, Hz */
} QzEscOutput;

/* QZ_ESC_PWM at 50 Hz, stop 5 %, Table 2: min 5.4/5.4/5.5/6.0 %, max 7.6 %; OneShot125 per tick. */
QzEscSettings qz_esc_default_settings(void);

/*
 * QZ_ERR_ARG unless the protocol is known, 1 <= rate_hz <= 500, oneshot_rate_hz is 0 or in
 * [1, 4000] and, for every motor, 0.1 <= stop_duty_pct <= min_duty_pct < max_duty_pct <= 90 and the
 * max pulse fits the frame with room for the frame gap (at most 90 % of it; for OneShot125 per tick
 * this is checked by qz_esc_output_at, which knows the frame).
 */
QzStatus qz_esc_check_settings(const QzEscSettings *settings);

/*
 * Pulses for the per-motor throttle in [0, 1] (clamped), for a timer ticking at
 * timer_clock_hz. QZ_ERR_ARG and no pulse at all (every field 0) when the settings fail the
 * check, the frame has fewer than 50 counts across the nominal 5 % span of the pulse (1 ms at
 * 50 Hz, 125 us for OneShot125: coarser than 2 % throttle steps), or the period does not fit
 * max_period_counts (e.g. 65535 for a 16-bit timer; 0 means no limit). The same as
 * qz_esc_output_at with no loop rate: OneShot125 per tick is then refused.
 */
QzStatus qz_esc_output(const QzEscSettings *settings, bool armed,
                       const float throttle[QZ_MOTOR_COUNT], uint32_t timer_clock_hz,
                       uint32_t max_period_counts, QzEscOutput *out);

/* As qz_esc_output, for a loop running at loop_rate_hz (the OneShot125 frame rate when
 * oneshot_rate_hz is 0; ignored otherwise; 0 if unknown). */
QzStatus qz_esc_output_at(const QzEscSettings *settings, bool armed,
                          const float throttle[QZ_MOTOR_COUNT], float loop_rate_hz,
                          uint32_t timer_clock_hz, uint32_t max_period_counts, QzEscOutput *out);

/* As qz_esc_output_at, motor by motor: run[i] says whether ESC i gets the pulse of throttle[i] or
 * the stop pulse (the vehicle's gate: all armed, one in a motor test, none otherwise). */
QzStatus qz_esc_output_motors(const QzEscSettings *settings, const bool run[QZ_MOTOR_COUNT],
                              const float throttle[QZ_MOTOR_COUNT], float loop_rate_hz,
                              uint32_t timer_clock_hz, uint32_t max_period_counts, QzEscOutput *out);

/* What an ESC frame is for settings that do not change from tick to tick: checked once
 * (qz_esc_timing, QZ_ERR_ARG as qz_esc_output_at refuses), then each tick's pulses without the
 * checks (qz_esc_output_timed; the vehicle keeps one in its motor stage). */
typedef struct {
    float frame_rate_hz;          /* frames per second sent, Hz */
    float duty_scale;             /* duty of the frame per duty % of the settings */
    uint32_t period_counts;       /* timer counts per frame */
} QzEscTiming;

QzStatus qz_esc_timing(const QzEscSettings *settings, float loop_rate_hz, uint32_t timer_clock_hz,
                       uint32_t max_period_counts, QzEscTiming *out);
void qz_esc_output_timed(const QzEscSettings *settings, const QzEscTiming *timing,
                         const bool run[QZ_MOTOR_COUNT], const float throttle[QZ_MOTOR_COUNT], QzEscOutput *out);

/* The frame rate the settings give at loop_rate_hz, Hz; 0 when it is not defined. */
float qz_esc_frame_rate_hz(const QzEscSettings *settings, float loop_rate_hz);

#endif
