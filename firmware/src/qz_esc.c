/* ESC output in PWM, PWM 400 Hz and OneShot125 (see qz_esc.h). */
#include "quetzal/qz_esc.h"

#include <math.h>

QzEscSettings qz_esc_default_settings(void)
{
    QzEscSettings s = {
        .rate_hz = 50.0f,
        .stop_duty_pct = 5.0f,
        .min_duty_pct = {5.4f, 5.4f, 5.5f, 6.0f},
        .max_duty_pct = {7.6f, 7.6f, 7.6f, 7.6f},
        .protocol = QZ_ESC_PWM,
        .oneshot_rate_hz = 0.0f,
    };
    return s;
}

float qz_esc_frame_rate_hz(const QzEscSettings *s, float loop_rate_hz)
{
    switch (s->protocol) {
    case QZ_ESC_PWM:
        return s->rate_hz;
    case QZ_ESC_PWM400:
        return 400.0f;
    case QZ_ESC_ONESHOT125:
        if (s->oneshot_rate_hz > 0.0f) {
            return s->oneshot_rate_hz;
        }
        return loop_rate_hz > 0.0f && loop_rate_hz <= 1e6f ? loop_rate_hz : 0.0f; /* NaN: 0 */
    default:
        return 0.0f;
    }
}

/* Duty of the frame sent per duty % of the settings: 1 for PWM, whose duty is its own frame's;
 * the others keep the 20 ms reference's pulse widths (/8 for OneShot125) in a shorter frame. */
static float duty_scale(const QzEscSettings *s, float frame_hz)
{
    if (s->protocol == QZ_ESC_PWM) {
        return 1.0f;
    }
    float ref_us_per_pct = s->protocol == QZ_ESC_ONESHOT125 ? 25.0f : 200.0f;
    return ref_us_per_pct * frame_hz * 1e-4f;
}

static QzStatus check_common(const QzEscSettings *s)
{
    if ((s->protocol != QZ_ESC_PWM && s->protocol != QZ_ESC_PWM400 && s->protocol != QZ_ESC_ONESHOT125) ||
        !(s->rate_hz >= QZ_ESC_RATE_MIN_HZ && s->rate_hz <= QZ_ESC_RATE_MAX_HZ) ||
        !(s->stop_duty_pct >= QZ_ESC_DUTY_MIN_PCT) ||
        !(s->oneshot_rate_hz == 0.0f ||
          (s->oneshot_rate_hz >= QZ_ESC_ONESHOT_RATE_MIN_HZ && s->oneshot_rate_hz <= QZ_ESC_ONESHOT_RATE_MAX_HZ))) {
        return QZ_ERR_ARG;
    }
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        if (!(s->stop_duty_pct <= s->min_duty_pct[i] && s->min_duty_pct[i] < s->max_duty_pct[i] &&
              s->max_duty_pct[i] <= QZ_ESC_DUTY_MAX_PCT)) {
            return QZ_ERR_ARG;
        }
    }
    return QZ_OK;
}

/* The longest pulse leaves a tenth of the frame for the gap the ESC needs to see its end. */
static QzStatus check_frame(const QzEscSettings *s, float frame_hz)
{
    float scale = duty_scale(s, frame_hz);
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        if (!(s->max_duty_pct[i] * scale <= QZ_ESC_DUTY_MAX_PCT)) {
            return QZ_ERR_ARG;
        }
    }
    return QZ_OK;
}

QzStatus qz_esc_check_settings(const QzEscSettings *s)
{
    if (check_common(s) != QZ_OK) {
        return QZ_ERR_ARG;
    }
    float frame = qz_esc_frame_rate_hz(s, 0.0f);
    return frame > 0.0f ? check_frame(s, frame) : QZ_OK; /* OneShot125 per tick: at output */
}

/* lroundf (halves away from zero) for 0 <= x < 2^32, without the library call: below 2^23,
 * x minus its truncation is exact, so the compare with one half is; from 2^23 up every float
 * is an integer already. */
static uint32_t round_nonneg(float x)
{
    if (x >= 8388608.0f) {
        return (uint32_t)x;
    }
    uint32_t k = (uint32_t)x;
    return x - (float)k >= 0.5f ? k + 1u : k;
}

static void set_pulse(QzEscOutput *out, int i, float duty_pct, float rate_hz)
{
    out->duty_pct[i] = duty_pct;
    out->pulse_us[i] = duty_pct * 1e4f / rate_hz; /* (duty/100) * (1e6 / rate) */
    /* Round to the nearest timer count; computed from the period so compare <= period always.
     * Duty (> 0, <= 90 %) times a period below 2e9 counts is in round_nonneg's range. */
    out->compare[i] = round_nonneg(duty_pct * 0.01f * (float)out->period_counts);
}

QzStatus qz_esc_output_at(const QzEscSettings *s, bool armed, const float throttle[QZ_MOTOR_COUNT],
                          float loop_rate_hz, uint32_t timer_clock_hz, uint32_t max_period_counts,
                          QzEscOutput *out)
{
    _Static_assert(QZ_MOTOR_COUNT == 4, "one run flag per motor below");
    const bool run[QZ_MOTOR_COUNT] = {armed, armed, armed, armed};
    return qz_esc_output_motors(s, run, throttle, loop_rate_hz, timer_clock_hz, max_period_counts, out);
}

QzStatus qz_esc_timing(const QzEscSettings *s, float loop_rate_hz, uint32_t timer_clock_hz,
                       uint32_t max_period_counts, QzEscTiming *t)
{
    float frame = qz_esc_frame_rate_hz(s, loop_rate_hz);
    if (check_common(s) != QZ_OK || !(frame > 0.0f) || check_frame(s, frame) != QZ_OK ||
        timer_clock_hz == 0) {
        return QZ_ERR_ARG;
    }
    float scale = duty_scale(s, frame);
    float period = (float)timer_clock_hz / frame;
    /* Fewer than 50 counts across the nominal 5 % span cannot resolve the 2 % throttle steps that
     * matter to an ESC (for PWM: a period under 1000 counts). The 2e9 cap keeps every count a
     * 32-bit value on the target. */
    if (period * 0.05f * scale < 50.0f || period > 2.0e9f ||
        (max_period_counts != 0 && period > (float)max_period_counts)) {
        return QZ_ERR_ARG;
    }
    t->frame_rate_hz = frame;
    t->duty_scale = scale;
    t->period_counts = round_nonneg(period);
    return QZ_OK;
}

QzStatus qz_esc_output_motors(const QzEscSettings *s, const bool run[QZ_MOTOR_COUNT],
                              const float throttle[QZ_MOTOR_COUNT], float loop_rate_hz,
                              uint32_t timer_clock_hz, uint32_t max_period_counts, QzEscOutput *out)
{
    QzEscTiming t;
    if (qz_esc_timing(s, loop_rate_hz, timer_clock_hz, max_period_counts, &t) != QZ_OK) {
        *out = (QzEscOutput){0};
        return QZ_ERR_ARG;
    }
    qz_esc_output_timed(s, &t, run, throttle, out);
    return QZ_OK;
}

void qz_esc_output_timed(const QzEscSettings *s, const QzEscTiming *timing, const bool run[QZ_MOTOR_COUNT],
                         const float throttle[QZ_MOTOR_COUNT], QzEscOutput *out)
{
    const float frame = timing->frame_rate_hz;
    const float scale = timing->duty_scale;
    /* Every field is written below. */
    out->period_counts = timing->period_counts;
    out->frame_rate_hz = frame;
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        float duty = s->stop_duty_pct;
        if (run[i] && isfinite(throttle[i])) {
            /* Clamped to [0, 1]; finite, so plain compares are fminf and fmaxf. */
            float t = throttle[i] > 0.0f ? throttle[i] : 0.0f;
            t = t < 1.0f ? t : 1.0f;
            duty = s->min_duty_pct[i] + t * (s->max_duty_pct[i] - s->min_duty_pct[i]);
        }
        set_pulse(out, i, duty * scale, frame);
    }
}

QzStatus qz_esc_output(const QzEscSettings *s, bool armed, const float throttle[QZ_MOTOR_COUNT],
                       uint32_t timer_clock_hz, uint32_t max_period_counts, QzEscOutput *out)
{
    return qz_esc_output_at(s, armed, throttle, 0.0f, timer_clock_hz, max_period_counts, out);
}
