/* ESC pulses against the paper's numbers (50 Hz, 5-10 % duty, Table 2's per-motor limits) and the
 * published widths of PWM at 400 Hz (1-2 ms) and OneShot125 (125-250 us). */
#include "qz_test.h"
#include "quetzal/qz_esc.h"

static void defaults_are_table_2(void)
{
    QzEscSettings s = qz_esc_default_settings();
    QZ_CHECK_NEAR(s.rate_hz, 50.0, 0.0);
    QZ_CHECK_NEAR(s.min_duty_pct[0], 5.4, 1e-6);
    QZ_CHECK_NEAR(s.min_duty_pct[2], 5.5, 1e-6);
    QZ_CHECK_NEAR(s.min_duty_pct[3], 6.0, 1e-6);
    QZ_CHECK_NEAR(s.max_duty_pct[1], 7.6, 1e-6);
    QZ_CHECK(qz_esc_check_settings(&s) == QZ_OK);
}

static void disarmed_always_sends_the_stop_pulse(void)
{
    QzEscSettings s = qz_esc_default_settings();
    const float full[4] = {1.0f, 1.0f, 1.0f, 1.0f};
    QzEscOutput o;
    QZ_CHECK(qz_esc_output(&s, false, full, 1000000u, 0u, &o) == QZ_OK);
    for (int i = 0; i < 4; i++) {
        QZ_CHECK_NEAR(o.duty_pct[i], 5.0, 1e-6);
        QZ_CHECK_NEAR(o.pulse_us[i], 1000.0, 1e-3); /* 5 % of 20 ms */
        QZ_CHECK(o.compare[i] == 1000u);            /* 1 MHz timer: one count per microsecond */
    }
    QZ_CHECK(o.period_counts == 20000u);
}

static void armed_throttle_spans_each_motors_calibrated_range(void)
{
    QzEscSettings s = qz_esc_default_settings();
    const float t[4] = {0.0f, 1.0f, 0.5f, 2.0f};
    QzEscOutput o;
    QZ_CHECK(qz_esc_output(&s, true, t, 1000000u, 0u, &o) == QZ_OK);
    QZ_CHECK_NEAR(o.duty_pct[0], 5.4, 1e-5);          /* throttle 0: motor 1's minimum */
    QZ_CHECK_NEAR(o.duty_pct[1], 7.6, 1e-5);          /* throttle 1: the 7.6 % maximum */
    QZ_CHECK_NEAR(o.duty_pct[2], 0.5 * (5.5 + 7.6), 1e-5);
    QZ_CHECK_NEAR(o.duty_pct[3], 7.6, 1e-5);          /* clamped */
    QZ_CHECK_NEAR(o.pulse_us[1], 1520.0, 1e-2);       /* 7.6 % at 50 Hz = 1.52 ms */
    QZ_CHECK(o.compare[1] == 1520u);
}

static void non_finite_throttle_stops_that_motor(void)
{
    QzEscSettings s = qz_esc_default_settings();
    const float t[4] = {NAN, 0.5f, INFINITY, -1.0f};
    QzEscOutput o;
    qz_esc_output(&s, true, t, 1000000u, 0u, &o);
    QZ_CHECK_NEAR(o.duty_pct[0], 5.0, 1e-6);
    QZ_CHECK_NEAR(o.duty_pct[2], 5.0, 1e-6);
    QZ_CHECK_NEAR(o.duty_pct[3], 6.0, 1e-6); /* negative clamps to throttle 0 */
}

static void timer_compare_scales_with_clock_and_rate(void)
{
    QzEscSettings s = qz_esc_default_settings();
    s.rate_hz = 400.0f;
    const float t[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    QzEscOutput o;
    /* 84 MHz timer at 400 Hz: 210000 counts do not fit a 16-bit timer ... */
    QZ_CHECK(qz_esc_output(&s, false, t, 84000000u, 65535u, &o) == QZ_ERR_ARG);
    QZ_CHECK(o.compare[0] == 0u && o.pulse_us[0] == 0.0f);
    /* ... but fit a 32-bit one; 5 % of 2.5 ms = 125 us = 10500 counts. */
    QZ_CHECK(qz_esc_output(&s, false, t, 84000000u, 0u, &o) == QZ_OK);
    QZ_CHECK(o.period_counts == 210000u);
    QZ_CHECK(o.compare[0] == 10500u);
    QZ_CHECK_NEAR(o.pulse_us[0], 125.0, 1e-3);
}

static void inconsistent_limits_are_refused(void)
{
    QzEscSettings s = qz_esc_default_settings();
    s.min_duty_pct[2] = 8.0f; /* above its max */
    QZ_CHECK(qz_esc_check_settings(&s) == QZ_ERR_ARG);
    s = qz_esc_default_settings();
    s.stop_duty_pct = 5.5f; /* above motor 1's minimum: the stop pulse would spin it */
    QZ_CHECK(qz_esc_check_settings(&s) == QZ_ERR_ARG);
    s = qz_esc_default_settings();
    s.rate_hz = NAN;
    QZ_CHECK(qz_esc_check_settings(&s) == QZ_ERR_ARG);
    s = qz_esc_default_settings();
    const float t[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    QzEscOutput o;
    QZ_CHECK(qz_esc_output(&s, false, t, 10000u, 0u, &o) == QZ_ERR_ARG); /* 200 counts: too coarse */
}


/* PWM at 400 Hz keeps the servo widths of the 50 Hz calibration: 1.0 ms stop, 1.52 ms full. */
static void pwm400_keeps_the_pulse_widths_in_a_shorter_frame(void)
{
    QzEscSettings s = qz_esc_default_settings();
    s.protocol = QZ_ESC_PWM400;
    QZ_CHECK(qz_esc_check_settings(&s) == QZ_OK);
    const float t[4] = {0.0f, 1.0f, 0.5f, 0.0f};
    QzEscOutput o;
    QZ_CHECK(qz_esc_output(&s, true, t, 1000000u, 0u, &o) == QZ_OK);
    QZ_CHECK(o.period_counts == 2500u); /* 2.5 ms */
    QZ_CHECK_NEAR(o.frame_rate_hz, 400.0, 0.0);
    QZ_CHECK_NEAR(o.pulse_us[0], 1080.0, 1e-2);     /* 5.4 % of 20 ms */
    QZ_CHECK_NEAR(o.pulse_us[1], 1520.0, 1e-2);
    QZ_CHECK_NEAR(o.pulse_us[2], 10.0 * (5.5 + 0.5 * 2.1) * 20.0, 2e-2);
    QZ_CHECK(o.compare[1] == 1520u);
    QZ_CHECK_NEAR(o.duty_pct[1], 100.0 * 1520.0 / 2500.0, 1e-4); /* of the frame sent */
    QZ_CHECK(qz_esc_output(&s, false, t, 1000000u, 0u, &o) == QZ_OK);
    QZ_CHECK_NEAR(o.pulse_us[3], 1000.0, 1e-2);
    /* a 12 % maximum would be 2.4 ms: no gap left in a 2.5 ms frame */
    s.max_duty_pct[2] = 12.0f;
    QZ_CHECK(qz_esc_check_settings(&s) == QZ_ERR_ARG);
}

/* OneShot125: an eighth of the widths, 125 us stop to 250 us nominal full, one frame per tick. */
static void oneshot125_sends_an_eighth_of_the_width_each_tick(void)
{
    QzEscSettings s = qz_esc_default_settings();
    s.protocol = QZ_ESC_ONESHOT125;
    QZ_CHECK(qz_esc_check_settings(&s) == QZ_OK); /* per tick: the frame is checked at output */
    const float t[4] = {0.0f, 1.0f, 0.25f, 0.0f};
    QzEscOutput o;
    QZ_CHECK(qz_esc_output(&s, true, t, 8000000u, 0u, &o) == QZ_ERR_ARG); /* no loop rate known */
    QZ_CHECK(o.period_counts == 0u && o.pulse_us[0] == 0.0f);
    QZ_CHECK(qz_esc_output_at(&s, true, t, 1000.0f, 8000000u, 0u, &o) == QZ_OK);
    QZ_CHECK_NEAR(o.frame_rate_hz, 1000.0, 0.0);
    QZ_CHECK(o.period_counts == 8000u);
    QZ_CHECK_NEAR(o.pulse_us[0], 135.0, 1e-3); /* 1080 / 8 */
    QZ_CHECK_NEAR(o.pulse_us[1], 190.0, 1e-3); /* 1520 / 8 */
    QZ_CHECK(o.compare[1] == 1520u);           /* 190 us at 8 MHz */
    QZ_CHECK_NEAR(o.duty_pct[1], 19.0, 1e-4);  /* of the 1 ms frame */
    QZ_CHECK(qz_esc_output_at(&s, false, t, 1000.0f, 8000000u, 0u, &o) == QZ_OK);
    QZ_CHECK_NEAR(o.pulse_us[2], 125.0, 1e-3);
    s.max_duty_pct[0] = 10.0f;
    QZ_CHECK(qz_esc_output_at(&s, false, t, 4000.0f, 8000000u, 0u, &o) == QZ_ERR_ARG); /* 250 of 250 us */
    QZ_CHECK(qz_esc_output_at(&s, false, t, NAN, 8000000u, 0u, &o) == QZ_ERR_ARG);
}

static void oneshot125_at_a_set_rate_ignores_the_loop(void)
{
    QzEscSettings s = qz_esc_default_settings();
    s.protocol = QZ_ESC_ONESHOT125;
    s.oneshot_rate_hz = 2000.0f;
    const float t[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    QzEscOutput o;
    QZ_CHECK(qz_esc_output(&s, false, t, 1000000u, 0u, &o) == QZ_OK);
    QZ_CHECK(o.period_counts == 500u && o.compare[0] == 125u);
    QZ_CHECK_NEAR(qz_esc_frame_rate_hz(&s, 8000.0f), 2000.0, 0.0);
    /* 100 kHz: 12.5 counts across the 125 us span, coarser than 2 % throttle steps */
    QZ_CHECK(qz_esc_output(&s, false, t, 100000u, 0u, &o) == QZ_ERR_ARG);
    s.oneshot_rate_hz = 0.5f;
    QZ_CHECK(qz_esc_check_settings(&s) == QZ_ERR_ARG);
    s = qz_esc_default_settings();
    s.protocol = (QzEscProtocol)7;
    QZ_CHECK(qz_esc_check_settings(&s) == QZ_ERR_ARG);
    QZ_CHECK(qz_esc_frame_rate_hz(&s, 1000.0f) == 0.0f);
}

int main(void)
{
    QZ_RUN(defaults_are_table_2);
    QZ_RUN(disarmed_always_sends_the_stop_pulse);
    QZ_RUN(armed_throttle_spans_each_motors_calibrated_range);
    QZ_RUN(non_finite_throttle_stops_that_motor);
    QZ_RUN(timer_compare_scales_with_clock_and_rate);
    QZ_RUN(inconsistent_limits_are_refused);
    QZ_RUN(pwm400_keeps_the_pulse_widths_in_a_shorter_frame);
    QZ_RUN(oneshot125_sends_an_eighth_of_the_width_each_tick);
    QZ_RUN(oneshot125_at_a_set_rate_ignores_the_loop);
    QZ_TEST_EXIT();
}
