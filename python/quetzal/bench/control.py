"""``quetzal bench control``: the closed loop in the lockstep simulator, against issue 7's targets.

Every case is one ``qs_run`` of the real vehicle tick at 1 kHz with the paper's gyros calibrated
((1.10)-(1.12), as after the rate-table calibration) and the simulator's default sensor noise:

* steps: on the gimbal stand, STABILIZED at a collective of 0.35, a 10 deg roll (then pitch) stick
  step; metrics from the *true* attitude change relative to the trim (its mean over the 0.5 s
  before the step), so an estimator offset is not counted as a control error: rise time 10-90 %,
  overshoot, 2 % settling (the last time outside +-2 % of the step), steady-state error (mean of
  the last 0.5 s), of the ensemble average of SEEDS seeded runs (the standard way to see a step
  response through noise), with the runs' spread about that average over the last 2 s beside it;
* impulse: a 0.05 N*m roll torque for 0.1 s while holding level; the time until the attitude is back
  within 2 deg of the trim and stays there;
* hover: free flight on a 1 m tether (slack in hover), STABILIZED at hover throttle; tilt RMS over
  the last 10 s, with the accelerometer as the firmware assumes it (uncalibrated), after
  ``quetzal calibrate acc`` on six simulated rest positions (the same simulated sensor), and after the
  firmware's board-level calibration (``level_rad`` from LEVEL_REST_S still on the ground).
Each is run per ESC output (the paper's 50 Hz PWM, 400 Hz PWM, OneShot125 once per tick); figures
for reading, never asserted. The steps are run with SEEDS noise seeds because the sensor noise alone
moves a single run by 0.1-0.17 deg (docs/control.md), about the 2 % band of a 10 deg step; the
impulse and the hover are one seeded run each.

The cases and their metrics are in control_cases.py, the calibrations before the calibrated hovers in
control_level.py; this module runs the whole set and formats it.
"""

from __future__ import annotations

from dataclasses import dataclass

from quetzal.bench.control_cases import (  # noqa: F401 - the bench's public names, as before the split
    DRAIN_AH,
    DRAIN_S,
    DRAIN_WINDOW,
    PAPER_GYRO,
    SEEDS,
    STEP_DEG,
    T_ARM,
    T_END,
    T_STEP,
    T_THROTTLE,
    Drain,
    Hover,
    Impulse,
    Step,
    _metrics,
    _response,
    _roll_pitch_deg,
    _scenario,
    drain,
    hover,
    impulse,
    step_metrics,
    steps,
)
from quetzal.bench.control_level import LEVEL_REST_S, acc_calibration, level_calibration, level_offsets  # noqa: F401

__all__ = ["run", "format_result", "ControlBench", "step_metrics"]

TARGETS = {"rise_s": 0.15, "overshoot_pct": 10.0, "settle_s": 0.4, "ss_error_deg": 0.3, "impulse_recover_s": 0.5,
           "hover_rms_deg": 1.0}
ESC_CASES = {"PWM 50 Hz (paper)": {"protocol": "pwm", "rate_hz": 50.0}, "PWM 400 Hz": {"protocol": "pwm400"},
             "OneShot125, 1 kHz": {"protocol": "oneshot125"}}


@dataclass(frozen=True)
class ControlBench:
    steps: tuple
    impulses: tuple
    hovers: tuple
    drains: tuple
    targets: dict


def run() -> ControlBench:
    st, im, ho = [], [], []
    for name, esc in ESC_CASES.items():
        st += steps(name, esc)
        im.append(impulse(name, esc))
        ho.append(hover(name, esc))
    acc = acc_calibration()
    for name, esc in ESC_CASES.items():
        ho.append(hover(f"{name}, acc calibrated", esc, acc))
    for name, esc in ESC_CASES.items():
        ho.append(hover(f"{name}, level calibrated", esc, level_rad=level_calibration(esc)))
    name = "PWM 400 Hz"
    dr = [drain(name, ESC_CASES[name], acc, c) for c in (True, False)]
    return ControlBench(tuple(st), tuple(im), tuple(ho), tuple(dr), TARGETS)


def format_result(r: ControlBench, text_table) -> str:
    T = r.targets
    runs = r.steps[0].runs if r.steps else 0
    out = ["quetzal bench control: lockstep, gimbal stand, STABILIZED, 1 kHz firmware, 10 deg stick steps "
           f"(true attitude change from trim; the average response of {runs} seeded runs, and the runs' spread about "
           "it over the last 2 s)",
           text_table(["ESC output", "axis", "rise s", "overshoot %", "2 % settle s", "ss error deg",
                       "runs' spread deg"],
                      [[s.esc, s.axis, f"{s.rise_s:.3f}", f"{s.overshoot_pct:.1f}", f"{s.settle_s:.3f}",
                        f"{s.ss_error_deg:.3f}", f"{s.spread_deg:.3f}"] for s in r.steps]
                      + [["target", "", f"<= {T['rise_s']}", f"<= {T['overshoot_pct']}", f"<= {T['settle_s']}",
                          f"<= {T['ss_error_deg']}", ""]]),
           "", "0.05 N*m roll torque for 0.1 s while holding level: back within 2 deg",
           text_table(["ESC output", "peak deg", "recovered after s"],
                      [[i.esc, f"{i.peak_deg:.2f}", f"{i.recover_s:.3f}"] for i in r.impulses]
                      + [["target", "", f"<= {T['impulse_recover_s']}"]]),
           "", "hover on a 1 m tether (last 10 s of 30); true tilt, its wobble about the mean, and the firmware's "
               "own estimate (the difference: the uncalibrated accelerometer's offset)",
           text_table(["ESC output", "tilt RMS deg", "tilt max deg", "wobble RMS deg", "estimate RMS deg", "height m"],
                      [[h.esc, f"{h.tilt_rms_deg:.2f}", f"{h.tilt_max_deg:.2f}", f"{h.tilt_wobble_deg:.2f}",
                        f"{h.estimate_rms_deg:.2f}", f"{h.height_m:.2f}"]
                       for h in r.hovers] + [["target", f"<= {T['hover_rms_deg']}", "", "", "", ""]]),
           "", f"hover as a {DRAIN_AH * 1000:.0f} mAh pack drains (STABILIZED at a fixed throttle, 3 m tether, "
               f"acc calibrated; {DRAIN_WINDOW[0]:.0f}-{DRAIN_WINDOW[1]:.0f} s): BAT_V_REF sag compensation on and off",
           text_table(["ESC output", "compensation", "pack V start", "pack V end", "thrust kept %", "height start m",
                       "height end m", "tilt RMS deg"],
                      [[d.esc, "on" if d.compensated else "off", f"{d.vbat_start_v:.2f}", f"{d.vbat_end_v:.2f}",
                        f"{100 * d.thrust_kept:.1f}", f"{d.height_start_m:.2f}", f"{d.height_end_m:.2f}",
                        f"{d.tilt_rms_deg:.2f}"] for d in r.drains])]
    return "\n".join(out)
