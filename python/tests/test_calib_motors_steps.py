"""Motor time constants from timed step logs: synthetic first-order responses and the simulator's
motors on its gimbal stand."""

import math

import pytest
from calib_motors_helpers import I0, KF, KM, KT, R_WIND, RPM, omega_ss, series, step_log

from quetzal.calib import motors


def test_time_constants_come_back_from_a_fast_step_log(rng):
    s, _ = step_log(rng, dt=0.001)
    r = motors.analyse([s], motors.Settings()).motors[0]
    assert r.tau_up_s == pytest.approx(0.03, rel=0.03) and r.tau_down_s == pytest.approx(0.06, rel=0.03)
    assert {st.direction for st in r.steps} == {"up", "down"} and len(r.steps) == 7
    assert r.log_period_s == pytest.approx(0.001)
    # Holds of 0.5 s settle: the steady levels are the model's speeds.
    assert r.level_rpm[1] == pytest.approx(omega_ss(5.6, 5.2) * RPM, rel=2e-3)


def test_a_slow_log_warns_that_it_cannot_resolve_the_time_constant(rng):
    s, _ = step_log(rng, dt=0.05, hold=1.0)
    report = motors.analyse([s], motors.Settings())
    assert report.warnings and any("not well below" in w and "tau/3" in w for w in report.warnings)
    assert any("not well below" in n for n in report.motors[0].notes)


@pytest.fixture(scope="module")
def sim_bench():
    """The simulator on its gimbal stand, ESCs driven 5.4..10 % while they saturate at 7.6 %.

    A stiff supply (no sag) keeps each rotor exactly first order; on a battery the four rotors
    couple through the pack's sag and the measured lag is shorter (docs/calibration.md).
    """
    from quetzal import sim

    script, t = [{"t_s": 0.5, "cmd": "arm"}], 1.0
    for value in [0.05 * k for k in range(1, 21)] + [0.6, 0.3, 0.1, 0.0]:
        script.append({"t_s": t, "cmd": "throttle", "value": round(value, 3)})
        t += 0.4
    log = sim.run(sim.parse_scenario({
        "scenario": {"duration_s": t, "seed": 1, "log_rate_hz": 1000.0},
        "mount": {"kind": "gimbal"},
        "airframe": {"internal_resistance_ohm": 1e-6, "capacity_ah": 1000.0},
        # A motor bench: arming checks only for the link and a low throttle (no attitude to wait for).
        "firmware": {"rate_hz": 1000.0, "esc": {"max_duty_pct": [10.0] * 4}, "supervisor": {"arm_checks": 6}},
        "script": script}, "motor-bench"))
    return log, [series(k + 1, log.esc_duty[:, k], log.motor_w[:, k] * RPM, t=log.t) for k in range(4)]


def test_simulated_bench_gives_back_the_plant_time_constants_and_saturation(sim_bench):
    _, data = sim_bench
    report = motors.analyse(data, motors.Settings(kf_n_s2=KF))
    for m in report.motors:
        assert m.tau_up_s == pytest.approx(0.03, rel=0.01) and m.tau_down_s == pytest.approx(0.06, rel=0.01)
        assert m.saturation_duty_pct == pytest.approx(7.6, abs=0.05) and m.max_duty_flag
    assert len(report.flags) == 4 and report.warnings == ()
    # Hover on the 12.6 V supply: w = sqrt(m g / 4 kF) needs v = R i + kt w, i = i0 + kM w^2 / kt.
    w = math.sqrt(0.4 * 9.80665 / 4 / KF)
    throttle = (R_WIND * (I0 + KM * w * w / KT) + KT * w) / 12.6
    for m, start in zip(report.motors, (5.2, 5.2, 5.3, 5.8)):
        # kF w(d)^2 is not exactly quadratic in duty (w is concave in the voltage): about 0.02 % off.
        assert m.hover_duty_pct == pytest.approx(start + throttle * (7.6 - start), abs=0.03)
