"""Motor and ESC characterisation against analytic bench models, the simulator and Table 2."""

import argparse
import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from quetzal.calib import motor_fits, motors
from quetzal.calib.cli_motors import register
from quetzal.cli import main as quetzal_main


def main(argv):
    """`quetzal calibrate motors ARGV`, in-process."""
    return quetzal_main(["calibrate", "motors", *argv])

# The simulator's powertrain (docs/simulator.md): the same constants, written out here.
KF, KM, KV, R_WIND, I0 = 5.8e-6, 7.7e-8, 1050.0, 0.35, 0.5
KT = 60.0 / (2.0 * math.pi * KV)
TABLE2_MIN = {1: (5.4, 787.5), 2: (5.4, 792.75), 3: (5.5, 808.5), 4: (6.0, 835.8)}  # duty %, rpm
TABLE2_MAX = {1: 942.9, 2: 943.95, 3: 949.2, 4: 945.0}                                # at 7.6 %
RPM = 60.0 / (2.0 * math.pi)
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def omega_ss(duty, start, full=7.6, vbat=11.1):
    """Steady rotor speed, rad/s: ESC deadband and saturation, winding equation, load kM w^2."""
    throttle = np.clip((np.asarray(duty) - start) / (full - start), 0.0, 1.0)
    v = np.clip(throttle * vbat - R_WIND * I0, 0.0, None)
    return 2.0 * v / (KT + np.sqrt(KT * KT + 4.0 * (R_WIND * KM / KT) * v))


def series(motor, duty, rpm, thrust=None, torque=None, t=None):
    nan = np.full(len(duty), np.nan)
    pick = lambda x: nan if x is None else np.asarray(x, float)  # noqa: E731
    return motors.MotorSeries(motor, np.asarray(duty, float), np.asarray(rpm, float), pick(thrust), pick(torque),
                              nan, nan, t)


def table2_like(esc_full=7.6, rng=None):
    """Table 2's rows made a bench sweep: still below each motor's minimum, linear to 7.6 %, flat beyond."""
    out = []
    d = np.round(np.arange(5.0, 10.001, 0.2), 3)
    for m, (d_min, r_min) in TABLE2_MIN.items():
        rpm = np.where(d < d_min - 1e-9, 0.0, r_min + (TABLE2_MAX[m] - r_min) * (np.minimum(d, esc_full) - d_min)
                       / (7.6 - d_min))
        if rng is not None:
            rpm = np.where(rpm > 0, rpm + rng.normal(0.0, 1.0, d.size), 0.0)
        out.append(series(m, d, rpm))
    return out


def write_csv(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(str(c) for c in r) for r in rows) + "\n")
    return path


# ---------------------------------------------------------------------------------------------
# Table 2


def test_table2_derived_columns_match_the_printed_values():
    from quetzal.paper import TABLE2_PRINTED

    rows = motors.paper_table2()
    assert len(rows) == len(TABLE2_PRINTED) == 8
    for row, (_, motor, pwm, mv, rpm_txt, degs_txt) in zip(rows, TABLE2_PRINTED):
        assert (row.motor, row.duty_pct, row.vrms_v) == (motor, float(pwm), float(mv) / 1000.0)
        # Half a unit of the last printed digit: 792.75 prints as 792.8, 943.95 as 944.
        rpm_dec = len(rpm_txt.split(".")[1]) if "." in rpm_txt else 0
        assert abs(row.rpm - float(rpm_txt)) <= 0.5 * 10.0**-rpm_dec + 1e-9
        assert abs(row.deg_s - float(degs_txt)) <= 0.5 + 1e-9
        assert row.rad_s == pytest.approx(row.rpm * 2 * math.pi / 60)


# ---------------------------------------------------------------------------------------------
# Steady points


def test_kf_and_km_come_back_within_their_standard_errors(rng):
    duty = np.round(np.arange(5.3, 7.6, 0.05), 3)
    w = omega_ss(duty, 5.2)
    sigma_f, sigma_q = 0.02, 3e-4
    thrust = KF * w**2 + rng.normal(0.0, sigma_f, w.size)
    torque = KM * w**2 + rng.normal(0.0, sigma_q, w.size)
    r = motors.analyse([series(1, duty, w * RPM, thrust, torque)], motors.Settings()).motors[0]
    assert abs(r.kf.k - KF) < 3.0 * r.kf.se and abs(r.km.k - KM) < 3.0 * r.km.se  # one draw: 3 sigma
    # The standard error is the textbook one for a line through the origin in w^2.
    spinning = w * RPM > 100.0
    assert r.kf.se == pytest.approx(sigma_f / math.sqrt(np.sum(w[spinning] ** 4)), rel=0.25)
    assert r.km.se == pytest.approx(sigma_q / math.sqrt(np.sum(w[spinning] ** 4)), rel=0.25)


def test_kf_standard_error_covers_the_truth_about_68_percent_of_the_time(rng):
    w = np.linspace(100.0, 900.0, 25)
    inside = 0
    for _ in range(400):
        fit = motor_fits.fit_square_law(w, KF * w**2 + rng.normal(0.0, 0.03, w.size))
        inside += abs(fit.k - KF) < fit.se
    assert 0.62 < inside / 400 < 0.74


@pytest.mark.parametrize("factor", [0.2, 0.5, 0.8])
def test_thrust_curve_factor_comes_back_from_data_made_with_it(rng, factor):
    zero, full, tmax = 5.3, 7.6, 4.9
    duty = np.round(np.arange(5.0, 7.601, 0.05), 3)
    u = np.clip((duty - zero) / (full - zero), 0.0, None)
    thrust = tmax * ((1 - factor) * u + factor * u * u)
    rpm = np.sqrt(thrust / KF) * RPM
    noisy = np.where(rpm > 0, thrust + rng.normal(0.0, 0.01, duty.size), 0.0)
    # A low spin threshold puts u = 0 where the data's thrust starts (the 100 rpm default would
    # shift it by 0.05 % * 100 / 600 rpm, and f by about as much as its standard error).
    r = motors.analyse([series(1, duty, rpm, noisy)], motors.Settings(spin_threshold_rpm=1.0)).motors[0]
    c = r.thrust_curve
    assert c.se < 0.05
    assert abs(c.factor - factor) < 3.0 * c.se
    assert c.thr_mdl_fac == pytest.approx(c.factor) and c.mot_thst_expo == pytest.approx(c.factor)
    assert c.zero_duty_pct == pytest.approx(zero, abs=0.03) and c.full_duty_pct == pytest.approx(full)
    assert c.mot_spin_max == pytest.approx((full - 5.0) / 5.0)
    # Hover where the true curve gives m g / 4, found independently by bisection.
    truth = brentq(lambda d: tmax * ((1 - factor) * (d - zero) / (full - zero) + factor * ((d - zero) / (full - zero))
                                     ** 2) - 0.4 * 9.80665 / 4, zero, full)
    assert r.hover_duty_pct == pytest.approx(truth, abs=0.01)
    assert r.lift_duty_pct == pytest.approx(duty[np.argmax(thrust >= 0.4 * 9.80665 / 4)])


def test_start_duty_interpolates_where_rpm_crosses_the_threshold():
    duty, rpm = [5.0, 5.2, 5.4, 5.6], [0.0, 0.0, 500.0, 900.0]
    r = motors.analyse([series(1, duty, rpm)], motors.Settings(spin_threshold_rpm=100.0)).motors[0]
    assert r.start_duty_pct == pytest.approx(5.2 + 0.2 * 100.0 / 500.0)


def test_rpm_fit_is_linear_for_a_line_and_matches_scipy():
    from scipy.stats import linregress

    duty = np.linspace(5.5, 7.5, 15)
    rpm = 1000.0 + 2500.0 * (duty - 5.5) + np.random.default_rng(3).normal(0.0, 5.0, duty.size)
    fit = motors.analyse([series(1, duty, rpm)], motors.Settings()).motors[0].rpm_fit
    ref = linregress(duty, rpm)
    assert len(fit.coeffs) == 2
    assert fit.coeffs == pytest.approx((ref.intercept, ref.slope), rel=1e-9)
    assert fit.r2 == pytest.approx(ref.rvalue**2, rel=1e-9)


def test_table2_like_sweep_finds_the_plateau_and_flags_the_low_maximum(rng):
    report = motors.analyse(table2_like(rng=rng), motors.Settings())
    for m in report.motors:
        assert m.saturation_duty_pct == pytest.approx(7.6, abs=0.02)
        assert m.max_duty_flag and m.max_usable_duty_pct == m.saturation_duty_pct
        # Spinning starts between the last still level and Table 2's minimum.
        assert TABLE2_MIN[m.motor][0] - 0.2 < m.start_duty_pct <= TABLE2_MIN[m.motor][0]
    assert len(report.flags) == 4 and all("erratum 5" in f for f in report.flags)
    for flag, m in zip(report.flags, report.motors):
        assert f"motor {m.motor} stops gaining speed at {m.saturation_duty_pct:.2f} % duty" in flag
    spread = {s.quantity: s for s in report.spread}
    starts = [m.start_duty_pct for m in report.motors]
    assert spread["start_duty_pct"].spread == pytest.approx(max(starts) - min(starts))
    assert spread["start_duty_pct"].spread == pytest.approx(0.6, abs=0.01)
    assert spread["start_duty_pct"].spread_pct == pytest.approx(100 * 0.6 / np.mean(starts), abs=0.2)
    assert spread["saturation_duty_pct"].spread < 0.04


def test_an_esc_that_reaches_its_nominal_top_is_not_flagged():
    report = motors.analyse(table2_like(esc_full=9.8), motors.Settings())
    assert report.flags == () and not any(m.max_duty_flag for m in report.motors)
    assert all(m.saturation_duty_pct == pytest.approx(9.8, abs=0.02) for m in report.motors)


def test_a_concave_curve_without_saturation_has_no_plateau():
    duty = np.round(np.arange(5.4, 10.001, 0.2), 3)
    rpm = 9000.0 * np.sqrt((duty - 5.2) / 4.8)  # slope halves across the range, never flat
    r = motors.analyse([series(1, duty, rpm)], motors.Settings()).motors[0]
    assert r.saturation_duty_pct is None and not r.max_duty_flag
    assert r.max_usable_duty_pct == pytest.approx(10.0)


# ---------------------------------------------------------------------------------------------
# Timed step logs


def step_log(rng, dt, tau_up=0.03, tau_down=0.06, hold=0.5, noise_rpm=5.0):
    """First-order rpm response to duty holds; each command lands 0.3 dt after a sample."""
    duties = [5.0, 5.6, 6.2, 6.8, 7.4, 6.6, 5.8, 5.0]
    speed = {d: omega_ss(d, 5.2) * RPM for d in duties}
    t = np.arange(0.0, hold * len(duties), dt)
    k = np.minimum((t // hold).astype(int), len(duties) - 1)
    duty_cmd = np.array(duties)[k]
    rpm = np.zeros_like(t)
    for i in range(1, len(duties)):
        t0 = i * hold + 0.3 * dt
        r0, r1 = speed[duties[i - 1]], speed[duties[i]]
        tau = tau_up if r1 > r0 else tau_down
        after = t >= t0
        rpm += np.where(after, (r1 - r0) * (1 - np.exp(-(t - t0) / tau)), 0.0)
    # The log records the duty at each sample: a command after a sample shows from the next one.
    logged = np.array(duties)[np.minimum(((t - 0.3 * dt) // hold).astype(int).clip(0), len(duties) - 1)]
    rpm = np.clip(rpm + speed[duties[0]] + rng.normal(0.0, noise_rpm, t.size) * (rpm > 0), 0.0, None)  # a tachometer
    return series(1, logged, rpm, t=t), duty_cmd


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


# ---------------------------------------------------------------------------------------------
# The command line


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def bench_csv(path, with_thrust=True):
    rows = []
    for s in table2_like():
        for d, r in zip(s.duty_pct, s.rpm):
            rows.append([s.motor, d, f"{r:.3f}"] + ([f"{KF * (r / RPM * 4.5) ** 2:.5f}"] if with_thrust else []))
    return write_csv(path, ["motor", "duty_pct", "rpm"] + (["thrust_n"] if with_thrust else []), rows)


def test_cli_json_out_and_plot_and_force(tmp_path, capsys):
    csv_path, out, png = bench_csv(tmp_path / "bench.csv"), tmp_path / "motors.json", tmp_path / "motors.png"
    code, stdout, _ = run_cli(capsys, str(csv_path), "--json", "--out", str(out), "--plot", str(png))
    assert code == 0
    doc = json.loads(stdout)
    assert doc == json.loads(out.read_text()) and png.read_bytes()[:8] == PNG_MAGIC
    assert doc["format_version"] == 1 and len(doc["motors"]) == 4 and len(doc["flags"]) == 4
    assert doc["motors"][0]["thrust_curve"]["thr_mdl_fac"] is not None and doc["settings"]["mass_kg"] == 0.4
    before = out.read_text()
    code, stdout, err = run_cli(capsys, str(csv_path), "--out", str(out), "--mass-kg", "0.5")
    assert code == 2 and stdout == "" and "--force" in err and len(err.strip().splitlines()) == 1
    assert out.read_text() == before
    code, stdout, _ = run_cli(capsys, str(csv_path), "--out", str(out), "--mass-kg", "0.5", "--force")
    assert code == 0 and json.loads(out.read_text())["settings"]["mass_kg"] == 0.5
    assert "FLAG: motor 1 stops gaining speed at 7.60 %" in stdout and "THR_MDL_FAC" in stdout


def test_cli_step_log_plot_and_slow_log_warning_on_stderr(tmp_path, capsys, rng):
    s, _ = step_log(rng, dt=0.05, hold=1.0)
    path = write_csv(tmp_path / "steps.csv", ["t", "motor", "duty_pct", "rpm"],
                     [[f"{t:.4f}", 1, d, f"{r:.2f}"] for t, d, r in zip(s.t_s, s.duty_pct, s.rpm)])
    code, out, err = run_cli(capsys, str(path), "--plot", str(tmp_path / "steps.png"))
    assert code == 0 and "warning" in err and "tau/3" in err
    assert (tmp_path / "steps.png").read_bytes()[:8] == PNG_MAGIC


def test_cli_vrms_rows_give_table2_derived_columns(tmp_path, capsys):
    rows = [[m, d, v] for m, d, v in [(1, 5.4, 0.750), (1, 7.6, 0.898), (2, 5.4, 0.755), (2, 7.6, 0.899)]]
    code, out, _ = run_cli(capsys, str(write_csv(tmp_path / "t2.csv", ["motor", "duty_pct", "vrms_v"], rows)),
                           "--json")
    derived = json.loads(out)["derived"]
    assert code == 0 and [d["rpm"] for d in derived] == pytest.approx([787.5, 942.9, 792.75, 943.95])
    assert [d["deg_s"] for d in derived] == pytest.approx([4725.0, 5657.4, 4756.5, 5663.7])


def test_register_adds_motors_to_a_subparsers_group(tmp_path, capsys):
    parser = argparse.ArgumentParser(prog="quetzal calibrate")
    register(parser.add_subparsers())
    args = parser.parse_args(["motors", str(bench_csv(tmp_path / "b.csv", with_thrust=False)), "--kf", "5.8e-6"])
    assert args.func(args) == 0 and args.run is args.func
    assert "Duty, % of the PWM period" in capsys.readouterr().out


BAD = {
    "missing column": (["motor", "rpm"], [[1, 900]], "missing column duty_pct"),
    "no speed": (["motor", "duty_pct"], [[1, 6.0]], "missing column rpm"),
    "nan": (["motor", "duty_pct", "rpm"], [[1, 6.0, 900], [1, 6.2, "nan"]], "NaN"),
    "not a number": (["motor", "duty_pct", "rpm"], [[1, "six", 900]], "not a number"),
    "time backwards": (["t", "motor", "duty_pct", "rpm"], [[0.0, 1, 6.0, 900], [0.2, 1, 6.0, 900],
                                                          [0.1, 1, 6.0, 900]], "not increasing"),
    "mixed speed units": (["motor", "duty_pct", "rpm", "omega_rad_s"], [[1, 6.0, 900, 94]], "mixed units"),
    "duty as a fraction": (["motor", "duty_pct", "rpm"], [[1, 0.06, 900], [1, 0.07, 950]], "fraction"),
    "duty as microseconds": (["motor", "duty_pct", "rpm"], [[1, 1500, 900]], "microseconds"),
    "unitless thrust": (["motor", "duty_pct", "rpm", "thrust"], [[1, 6.0, 900, 1.0]], "no unit"),
    "motor not whole": (["motor", "duty_pct", "rpm"], [[1.5, 6.0, 900]], "whole number"),
    "never spins": (["motor", "duty_pct", "rpm"], [[1, 6.0, 0], [1, 7.0, 50]], "no motor spins"),
    "short row": (["motor", "duty_pct", "rpm"], [[1, 6.0]], "fields"),
    "header only": (["motor", "duty_pct", "rpm"], [], "no data rows"),
    "a ramp, no holds": (["t", "motor", "duty_pct", "rpm"], [[0.01 * i, 1, 5 + 0.1 * i, 100 * i] for i in range(20)],
                         "ramp"),
    "negative rpm": (["motor", "duty_pct", "rpm"], [[1, 6.0, -900]], "negative"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, case):
    header, rows, needle = BAD[case]
    code, out, err = run_cli(capsys, str(write_csv(tmp_path / "bad.csv", header, rows)))
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and needle in err and "Traceback" not in err


@pytest.mark.parametrize("argv, needle", [
    (["/nonexistent/bench.csv"], "cannot read"),
    (["BENCH", "--esc-min-duty", "10", "--esc-max-duty", "5"], "must be below"),
    (["BENCH", "--mass-kg", "heavy"], "not a number"),
    (["BENCH", "--out", "/nonexistent/dir/out.json"], "folder does not exist"),
])
def test_bad_arguments_are_one_line_and_exit_2(tmp_path, capsys, argv, needle):
    path = str(bench_csv(tmp_path / "b.csv"))
    code, out, err = run_cli(capsys, *[path if a == "BENCH" else a for a in argv])
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and needle in err
