"""The closed-loop modes through the real vehicle tick in the lockstep simulator (issue 7):
battery-sag compensation, and a closed-loop mode refused where the controller cannot run."""

import numpy as np
import pytest

from quetzal import sim
from quetzal.core import lib

PAPER_GYRO = {"m": [0.64, 0.63, 0.627], "b": [0.273, -0.090, 9.045]}


def _stand(firmware: dict, capacity_ah: float = 2.2, duration_s: float = 12.0, throttle: float = 0.31):
    log_rate = min(100.0, firmware.get("rate_hz", 1000.0))
    return sim.run(sim.parse_scenario({
        "scenario": {"name": "closed-loop", "duration_s": duration_s, "seed": 4, "log_rate_hz": log_rate},
        "airframe": {"esc_start_duty_pct": 5.2, "esc_full_duty_pct": 7.6, "capacity_ah": capacity_ah},
        "mount": {"kind": "gimbal"},
        "firmware": {"rate_hz": 1000.0, "esc": {"min_duty_pct": [5.4] * 4, "max_duty_pct": [7.6] * 4},
                     "gyro": PAPER_GYRO, **firmware},  # firmware's keys win
        "script": [{"t_s": 0.5, "cmd": "mode", "mode": "stabilized"}, {"t_s": 7.0, "cmd": "arm"},
                   {"t_s": 7.5, "cmd": "throttle", "value": throttle}]}))


def _thrust_kept(log) -> float:
    """Rotor thrust (sum of w^2, F = kF w^2) over the last 2 s against 10-12 s."""
    w2 = (np.asarray(log.motor_w) ** 2).sum(axis=1)
    t = np.asarray(log.t)
    return float(w2[t > t[-1] - 2.0].mean() / w2[(t > 10.0) & (t < 12.0)].mean())


def test_battery_sag_is_compensated_in_the_closed_loop_modes():
    # A small pack (50 mAh) sags from 12.3 V to about 11.1 V in 30 s at hover thrust: thrust falls
    # with the square of the voltage unless the throttles are scaled by BAT_V_REF / V.
    off = _stand({"battery_ref_v": 0.0}, capacity_ah=0.05, duration_s=40.0)
    on = _stand({}, capacity_ah=0.05, duration_s=40.0)
    assert off.vbat[-1] < 11.3 and on.vbat[-1] < 11.3
    assert _thrust_kept(off) < 0.86
    assert _thrust_kept(on) > 0.9
    assert np.count_nonzero(on.armed) > 0 and on.armed[-1] == 1


def test_a_closed_loop_mode_is_refused_at_the_papers_10_hz():
    # The rate loop's D filter (20 Hz) cannot run at 10 Hz: STABILIZED is refused and OPEN_LOOP flies.
    log = _stand({"rate_hz": 10.0}, duration_s=9.0)
    assert np.any(log.fw_flags & lib.QZ_VEHICLE_MODE_REFUSED)
    at_1khz = _stand({}, duration_s=9.0)
    assert not np.any(at_1khz.fw_flags & lib.QZ_VEHICLE_MODE_REFUSED)


# The loop as the issue asks (1 kHz) with 400 Hz and OneShot125 ESCs, and an 8 kHz loop whose
# estimator and controller run at 1 kHz (EST_RATE_DIV, CTL_RATE_DIV = 8: Betaflight's shape).
@pytest.mark.parametrize("protocol, rate_hz, divider", [("pwm400", 1000.0, 1), ("oneshot125", 1000.0, 1),
                                                         ("oneshot125", 8000.0, 8)])
def test_a_stabilized_roll_step_is_fast_and_reaches_the_setpoint(protocol, rate_hz, divider):
    from quetzal.bench.control import STEP_DEG, T_STEP, _roll_pitch_deg, step_metrics

    log = sim.run(sim.parse_scenario({
        "scenario": {"name": "step", "duration_s": 13.0, "seed": 11, "log_rate_hz": 1000.0},
        "airframe": {"esc_start_duty_pct": 5.2, "esc_full_duty_pct": 7.6},
        "mount": {"kind": "gimbal", "roll_limit_deg": 30.0, "pitch_limit_deg": 30.0},
        "firmware": {"rate_hz": rate_hz, "ahrs_divider": divider, "control_divider": divider,
                     "esc": {"protocol": protocol, "min_duty_pct": [5.4] * 4, "max_duty_pct": [7.6] * 4,
                             "oneshot_rate_hz": 2000.0},  # OneShot125's up-to-250 us frames need <= 4 kHz
                     "gyro": PAPER_GYRO},
        "script": [{"t_s": 0.5, "cmd": "mode", "mode": "stabilized"}, {"t_s": 7.0, "cmd": "arm"},
                   {"t_s": 7.2, "cmd": "throttle", "value": 0.35},
                   {"t_s": T_STEP, "cmd": "sticks", "value": [STEP_DEG / 30.0, 0.0, 0.0]}]}))
    roll = _roll_pitch_deg(np.asarray(log.q))[:, 0]
    rise, overshoot, _settle, ss_error = step_metrics(np.asarray(log.t), roll, T_STEP, STEP_DEG)
    # The targets with margin (rise 0.15 s, overshoot 10 %, steady error 0.3 deg); the 2 %
    # settling of one run is at the mercy of the sensor noise (sim/tests/test_control_loop.c
    # averages 12 runs for it).
    assert rise < 0.12 and overshoot < 8.0 and ss_error < 0.25
    assert log.armed[-1] == 1 and np.all(np.isfinite(log.q_est))


def test_a_gyro_failsafe_stops_the_motors_within_an_esc_period_and_is_in_the_log():
    # A railed gyro axis while flying STABILIZED: the gyro failsafe (FS_GYRO, after gyro_fault_s)
    # disarms, and the 50 Hz ESCs latch the stop pulse at their next 20 ms frame. A 10 Hz log
    # still holds the one-tick events.
    fault = {"t_s": 10.0, "cmd": "sensor_fault", "sensor": "gyro", "axis": "x", "fault": "rail_high",
             "duration_s": 2.0}
    runs = {}
    for log_rate in (1000.0, 10.0):
        sc = sim.parse_scenario({
            "scenario": {"name": "gyro-fault", "duration_s": 12.0, "seed": 4, "log_rate_hz": log_rate},
            "airframe": {"esc_start_duty_pct": 5.2, "esc_full_duty_pct": 7.6},
            "mount": {"kind": "gimbal"},
            "firmware": {"rate_hz": 1000.0, "esc": {"min_duty_pct": [5.4] * 4, "max_duty_pct": [7.6] * 4},
                         "gyro": PAPER_GYRO},
            "script": [{"t_s": 0.5, "cmd": "mode", "mode": "stabilized"}, {"t_s": 7.0, "cmd": "arm"},
                       {"t_s": 7.5, "cmd": "throttle", "value": 0.31}, fault]})
        runs[log_rate] = sim.run(sc)
    fast, slow = runs[1000.0], runs[10.0]
    gyro_fault_s = lib.qz_supervisor_default_settings().gyro_fault_s
    acted = np.nonzero(fast.sup_events & lib.QZ_SUP_EVENT_FAILSAFE)[0]
    assert len(acted) == 1 and fast.failsafe[acted[0]] == lib.QZ_FS_GYRO
    t_act = fast.t[acted[0]]
    assert 10.0 + gyro_fault_s - 0.002 <= t_act <= 10.0 + gyro_fault_s + 0.002
    assert fast.armed[acted[0] - 1] == 1 and fast.armed[acted[0]] == 0
    assert fast.flight_mode[acted[0] - 1] == lib.QZ_FLIGHT_STABILIZED
    assert fast.flight_mode[acted[0]] == lib.QZ_FLIGHT_OPEN_LOOP
    stopped = np.all(fast.esc_duty <= 5.0 + 1e-9, axis=1)  # every ESC on the 5 % stop pulse
    first_stop = np.argmax(stopped & (fast.t >= t_act))
    assert fast.t[first_stop] - t_act <= 0.020 + 1e-9  # one 50 Hz frame
    assert np.all(stopped[first_stop:])
    # The 10 Hz log: one row carries the failsafe, and says which.
    rows = np.nonzero(slow.sup_events & lib.QZ_SUP_EVENT_FAILSAFE)[0]
    assert len(rows) == 1 and slow.failsafe[rows[0]] == lib.QZ_FS_GYRO
    assert np.count_nonzero(slow.sup_events & lib.QZ_SUP_EVENT_ARMED) == 1
