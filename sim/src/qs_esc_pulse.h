/* What the simulated ESC reads from the firmware's output: the pulse width, as a real one does.
 * The plant's ESC thresholds (esc_start/full_duty_pct) are in % of the paper's 20 ms frame, so a
 * servo pulse of w us reads as w / 200 % at any frame rate, and a OneShot125 pulse (an eighth of
 * the servo width) as w / 25 %. */
#ifndef QS_ESC_PULSE_H
#define QS_ESC_PULSE_H

#include "quetzal/qz_esc.h"

static inline void qs_esc_pulse_duty(const QzEscSettings *esc, const QzEscOutput *out, double duty[4])
{
    const double us_per_pct = esc->protocol == QZ_ESC_ONESHOT125 ? 25.0 : 200.0;
    for (int i = 0; i < 4; i++) {
        duty[i] = (double)out->pulse_us[i] / us_per_pct;
    }
}

#endif
