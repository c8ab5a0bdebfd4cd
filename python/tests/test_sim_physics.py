"""The simulator through the Python API against analytic expectations and the paper's numbers."""

import math
from pathlib import Path

import numpy as np
import pytest

from quetzal import sim

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
# One ADC count of the paper's gyro chain, in deg/s of reading: 3.3 V / 1023 counts / 2 mV per deg/s.
COUNT_DPS = 3.3 / 1023 / 0.002
TABLE2_MIN, TABLE2_MAX = (5.4, 5.4, 5.5, 6.0), 7.6  # the paper's per-motor duty ranges, %
# The sensor's errors, set explicitly so that the expectations below do not lean on C defaults.
GYRO_M, GYRO_B = (0.64, 0.63, 0.627), (0.273, -0.090, 9.045)


def clean_gyro():
    return {"scale": list(GYRO_M), "bias": list(GYRO_B), "misalignment": [[0.0] * 3] * 3,
            "bias_rw_density": 0.0, "temp_coeff": 0.0, "noise_density": 0.05}


# A table whose PI zero cancels the motor pole: closed loop first order with tau = R J / (kt kp).
J, KT, R, B_FRICTION, TAU = 0.02, 0.4, 2.5, 2e-3, 0.2
KP = R * J / (KT * TAU)
KI = KP * (KT * KT / R + B_FRICTION) / J
STEPS = ((0.0, 0.0), (0.5, 10.0), (2.5, 25.0), (4.5, 40.0))  # (t_s, deg/s)


@pytest.fixture(scope="module")
def table_log():
    return sim.run(sim.parse_scenario({
        "scenario": {"duration_s": 6.5, "seed": 3},
        "sensors": {"gyro": clean_gyro()},
        "mount": {"kind": "rate_table", "table_axis_body": "x", "table_inertia_kgm2": J, "table_motor_kt": KT,
                  "table_motor_resistance_ohm": R, "table_friction_nm_per_rads": B_FRICTION, "table_kp": KP,
                  "table_ki": KI, "table_kd": 0.0,
                  "profile": [{"t_s": t, "rate_dps": r} for t, r in STEPS]},
        "firmware": {"rate_hz": 100.0, "estimator": "paper", "attitude": {"step_s": 0.01},
                     "gyro": {"m": list(GYRO_M), "b": list(GYRO_B)}},
    }, "table"))


def test_rate_table_follows_the_first_order_response_of_its_pi_loop(table_log):
    t = table_log.t
    expected = np.zeros_like(t)
    for (_t0, r0), (t1, r1) in zip(STEPS, STEPS[1:]):
        expected += np.where(t >= t1, math.radians(r1 - r0) * (1 - np.exp(-(t - t1) / TAU)), 0.0)
    assert np.max(np.abs(table_log.table_rate - expected)) < 1e-6
    for t1, r1 in STEPS[1:]:  # within 2 % of the step after four time constants
        i = np.searchsorted(t, t1 + 4 * TAU)
        assert abs(table_log.table_rate[i] - math.radians(r1)) < 0.02 * math.radians(15.0)


def test_estimated_roll_ramps_at_each_plateau_rate_within_the_calibration_error(table_log):
    t, phi = table_log.t, np.unwrap(table_log.euler_est[:, 2])
    ends = [s[0] for s in STEPS[2:]] + [t[-1]]
    for (t1, rate), end in zip(STEPS[1:], ends):
        on = (t >= t1 + 5 * TAU) & (t <= end)
        slope = math.degrees(np.polyfit(t[on], phi[on], 1)[0])
        # Half a count of quantisation on the mean, in rate: 0.5 * COUNT_DPS / m, plus noise.
        assert slope == pytest.approx(rate, abs=0.5 * COUNT_DPS / GYRO_M[0] + 0.3)


def test_calibration_run_finds_the_simulated_gyro_errors_again():
    # The paper's calibration (1.10): fit reading = m * rate + b on the plateau means of the run.
    log = sim.run(SCENARIOS / "paper-rate-table.toml")
    reading = (log.gyro_raw[:, 0] * 3.3 / 1023 - 1.35) / 0.002  # the nominal chain, deg/s
    plateau_t, rates, means = np.arange(0.0, 101.0, 10.0), [], []
    for t0 in plateau_t:
        on = (log.t >= t0 + 2.0) & (log.t < t0 + 10.0)
        rates.append(np.degrees(log.table_rate[on]).mean())
        means.append(reading[on].mean())
    m, b = np.polyfit(rates, means, 1)
    assert rates[-1] == pytest.approx(50.0, abs=0.01)
    # Quantisation biases each plateau mean by at most half a count, the fit's offset likewise.
    assert m == pytest.approx(GYRO_M[0], abs=COUNT_DPS / 50.0)
    assert b == pytest.approx(GYRO_B[0], abs=0.5 * COUNT_DPS + 0.1)


def test_open_loop_stand_duty_follows_the_speed_command_into_table_2_ranges():
    sc = sim.load_scenario(SCENARIOS / "paper-open-loop-stand.toml")
    log = sim.run(sc)
    throttles = [c for c in sc.script if c.cmd == "throttle"]
    speeds = []
    for c, nxt in zip(throttles, throttles[1:]):
        on = (log.t >= c.t_s + 0.5) & (log.t < nxt.t_s)
        thr = c.value[0]
        expected = [lo + thr * (TABLE2_MAX - lo) for lo in TABLE2_MIN]
        assert np.allclose(log.esc_duty[on], expected, atol=1e-4)
        speeds.append(log.motor_w[on][-1])
    assert np.all(np.diff(np.array(speeds), axis=0) > 20.0)  # every motor speeds up at every step
    disarmed = log.t >= 21.5
    assert np.allclose(log.esc_duty[disarmed], 5.0, atol=1e-5) and np.all(log.motor_w[log.t > 23.0] < 1.0)
    before = (log.t > 0.05) & (log.t < 1.0)  # after the ESCs' first 20 ms frame, before arming
    assert np.allclose(log.esc_duty[before], 5.0, atol=1e-5)
    assert log.vbat.min() < 12.6 - 0.3 and log.ibat.max() > 5.0  # the load sags the pack


def test_disarmed_in_the_air_it_falls_freely_and_lands_on_the_floor():
    mass, drag, g, gear = 0.4, 0.05, 9.80665, 0.05
    log = sim.run(sim.parse_scenario({
        "scenario": {"duration_s": 7.0, "seed": 1},
        "airframe": {"mass_kg": mass, "drag_linear_n_per_mps": drag, "gravity_mps2": g, "gear_height_m": gear,
                     "esc_start_duty_pct": 5.2, "esc_full_duty_pct": 7.6},
        # Arming checks for the link and a low throttle only: the fall, not the estimator, is tested.
        "firmware": {"rate_hz": 100.0, "esc": {"min_duty_pct": 5.4, "max_duty_pct": 7.6},
                     "supervisor": {"arm_checks": 6}},
        "script": [{"t_s": 0.5, "cmd": "arm"}, {"t_s": 1.0, "cmd": "throttle", "value": 0.4},
                   {"t_s": 2.5, "cmd": "disarm"}],
    }, "fall"))
    z, vz, t = log.pos[:, 2], log.vel[:, 2], log.t
    assert z.min() < -3.0  # it climbed
    # The floor is a stiff spring-damper: the ~12 m/s impact sinks the gear a little, never through.
    assert z.max() < -gear / 2
    # Rotors spun down (tau_down 60 ms) and not yet on the ground: dv/dt = g - (c/m) v.
    falling = (t > 3.2) & (z < -0.5)
    assert np.count_nonzero(falling) > 50
    accel = np.gradient(vz, t)
    assert np.allclose(accel[falling], g - drag / mass * vz[falling], atol=0.02)
    assert z[-1] == pytest.approx(-gear, abs=2e-3) and abs(vz[-1]) < 1e-2
    assert np.allclose(log.pos[:, :2], 0.0, atol=1e-9)  # matched motors: straight up and down


def _rotation_since_start_deg(q, q_est):
    """Angle between the true rotation since the first row and the estimate (which starts level), deg."""
    from scipy.spatial.transform import Rotation

    true = Rotation.from_quat(q[:, [1, 2, 3, 0]])
    rel = true[0].inv() * true
    est = Rotation.from_quat(q_est[:, [1, 2, 3, 0]])
    return np.degrees((rel.inv() * est).magnitude())


def _rocking_on_the_stand(estimator):
    # The vehicle rocks on the gimbal stand, pushed by roll and pitch torques against the 30 deg
    # stops, firmware at 1 kHz with the calibrated gyros.
    script = [{"t_s": 0.0, "cmd": "arm"}]
    for k in range(8):
        sign = 1.0 if k % 2 == 0 else -1.0
        script.append({"t_s": 1.0 + k, "cmd": "torque", "value": [0.03 * sign, -0.02 * sign, 0.004],
                       "duration_s": 0.4})
    log = sim.run(sim.parse_scenario({
        "scenario": {"duration_s": 10.0, "seed": 5, "log_rate_hz": 100.0},
        "sensors": {"gyro": clean_gyro()},
        "mount": {"kind": "gimbal", "roll_limit_deg": 30.0, "pitch_limit_deg": 30.0},
        "firmware": {"rate_hz": 1000.0, "estimator": estimator, "attitude": {"step_s": 0.001, "rates": "linear"},
                     "gyro": {"m": list(GYRO_M), "b": list(GYRO_B)}},
        "script": script,
    }, "stand"))
    tilt = np.degrees(np.arccos(np.clip(1 - 2 * (log.q[:, 1] ** 2 + log.q[:, 2] ** 2), -1, 1)))
    assert tilt.max() > 10.0, "the torques should rock the vehicle well off level"
    return log


def test_gyro_only_firmware_estimate_tracks_the_truth_on_the_stand():
    # The paper's integrator: what remains is the calibration's rounding of the bias (a fraction
    # of a deg/s, dithered by the noise at 1 kHz) times the run time.
    log = _rocking_on_the_stand("paper")
    assert _rotation_since_start_deg(log.q, log.q_est).max() < 1.0


def test_default_firmware_estimate_keeps_the_inclination_on_the_stand():
    # Quetzal's estimator knows the absolute tilt. Its error is bounded by the accelerometer chain:
    # one count is 0.105 m/s^2 (0.6 deg of tilt per axis) and the simulated ADXL335 has ~1 %
    # scale and ~0.1 m/s^2 bias errors, about 1.5 deg together at worst, plus the filter's lag
    # while the stand rocks.
    log = _rocking_on_the_stand("quetzal")
    from scipy.spatial.transform import Rotation

    true_down = Rotation.from_quat(log.q[:, [1, 2, 3, 0]]).inv().apply([0.0, 0.0, 1.0])
    est_down = Rotation.from_quat(log.q_est[:, [1, 2, 3, 0]]).inv().apply([0.0, 0.0, 1.0])
    incl = np.degrees(np.arccos(np.clip(np.sum(true_down * est_down, axis=1), -1, 1)))
    assert incl.max() < 2.5
