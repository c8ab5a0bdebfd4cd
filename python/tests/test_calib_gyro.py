"""Gyro calibration: plateaus, the paper's fit, the full model, the static bias, the command line.

References: scipy.stats.linregress, known synthetic parameters (seeded), the
paper's printed fits (1.10)-(1.15), the simulator's gyro parameters (given in
the scenarios here) and the C core's qz_gyro front end.
"""

import datetime
import json
import math

import numpy as np
import pytest
from scipy import signal, stats

from quetzal import sim
from quetzal.calib import (GyroCalibrationError, GyroRecord, apply_calibration, calibrate, find_plateaus, fit_line,
                           read_sim_log, static_bias)
from quetzal.cli import main as quetzal_main


def main(argv):
    """`quetzal calibrate gyro ARGV`, in-process."""
    return quetzal_main(["calibrate", "gyro", *argv])

PAPER_M = np.array([0.64, 0.63, 0.627])
PAPER_B = np.array([0.273, -0.090, 9.045])
PAPER_RATES = np.arange(0.0, 51.0, 5.0)
COUNTS_PER_DPS = 1023 / 3.3 * 0.002  # the default chain: 2 mV per deg/s of reading, 10 bits at 3.3 V
ZERO_COUNTS = 1.35 / 3.3 * 1023
AXES = "xyz"


def table_record(rng, rates, axis, s, b, dwell_s=6.0, rate_hz=20.0, noise=0.2, tau_s=0.15, t0=0.0, temp=None,
                 force=None, source="synthetic"):
    """A rate-table run: the set-point steps through ``rates`` (deg/s) about ``axis``, the table follows it
    as a first-order lag, and the reading is s @ rate + b (+ force/temperature terms) + white noise."""
    n = int(dwell_s * rate_hz)
    sp = np.repeat(np.asarray(rates, float), n)
    a = math.exp(-1.0 / (rate_hz * tau_s))
    follow, _ = signal.lfilter([1 - a], [1, -a], sp, zi=[a * sp[0]])
    ref = np.zeros((len(sp), 3))
    ref[:, AXES.index(axis)] = follow
    raw = ref @ np.asarray(s).T + b + noise * rng.standard_normal(ref.shape)
    if force is not None:
        raw += np.asarray(force[0]) @ np.asarray(force[1]).T  # (f, G)
    temp_c = None
    if temp is not None:
        temp_c, coeffs = np.interp(np.arange(len(sp)), [0, len(sp) - 1], temp[0]), np.asarray(temp[1])
        raw += (temp_c[:, None] - temp[2]) ** np.arange(1, coeffs.shape[1] + 1) @ coeffs.T
    f = None if force is None else np.broadcast_to(force[0], ref.shape)
    return GyroRecord(t0 + np.arange(len(sp)) / rate_hz, ref, raw, "deg/s", temp_c=temp_c, force_mps2=f,
                      source=source)


def write_csv(path, rec: GyroRecord, extra=None):
    cols = {"t": rec.t, **{f"ref_{a}": rec.ref_dps[:, i] for i, a in enumerate(AXES)},
            **{f"raw_{a}": rec.raw[:, i] for i, a in enumerate(AXES)}}
    if rec.temp_c is not None:
        cols["temp_c"] = rec.temp_c
    if rec.force_mps2 is not None:
        cols.update({f"acc_{a}": rec.force_mps2[:, i] for i, a in enumerate(AXES)})
    cols.update(extra or {})
    np.savetxt(path, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols), comments="",
               fmt="%.10g")
    return path


def run_cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# ---------------------------------------------------------------------------------------------
# The paper's model


def test_line_fit_matches_scipy_linregress(rng):
    x = np.linspace(0, 50, 11)
    y = 0.63 * x - 0.09 + rng.normal(0, 0.3, x.size)
    m, b, m_se, b_se, _ = fit_line(x, y)
    ref = stats.linregress(x, y)
    assert (m, b, m_se, b_se) == pytest.approx((ref.slope, ref.intercept, ref.stderr, ref.intercept_stderr), rel=1e-9)


def paper_records(rng, noise):
    """The paper's three runs (Fig. 9): 0..50 deg/s by 5 about each axis, 10 s steps at 10 Hz."""
    return [table_record(rng, PAPER_RATES, a, np.diag(PAPER_M), PAPER_B, dwell_s=10.0, rate_hz=10.0, noise=noise,
                         t0=200.0 * i, source=f"run-{a}") for i, a in enumerate(AXES)]


def test_paper_model_returns_the_papers_fits_from_noise_free_plateaus(rng):
    cal = calibrate(paper_records(rng, 0.0), "paper")
    assert [ln.m for ln in cal.lines] == pytest.approx(PAPER_M, abs=1e-9)
    assert [ln.b for ln in cal.lines] == pytest.approx(PAPER_B, abs=1e-9)
    assert [len(ln.rates_dps) for ln in cal.lines] == [11 + 2] * 3  # 11 steps, plus the rest steps of the other runs


def test_paper_model_returns_the_papers_fits_from_noisy_plateaus(rng):
    cal = calibrate(paper_records(rng, 0.16), "paper")  # the simulator's 10 Hz noise, 0.05 deg/s/sqrt(Hz)
    m, b = np.array([ln.m for ln in cal.lines]), np.array([ln.b for ln in cal.lines])
    m_se, b_se = np.array([ln.m_se for ln in cal.lines]), np.array([ln.b_se for ln in cal.lines])
    assert np.all(np.abs(m - PAPER_M) < 4 * m_se) and np.all(np.abs(b - PAPER_B) < 4 * b_se)
    assert np.all(m_se < 5e-4) and np.all(b_se < 0.02)
    assert np.round(m[:2], 2) == pytest.approx(PAPER_M[:2]) and round(m[2], 3) == pytest.approx(0.627)
    # (1.13)-(1.15): the gains are 1/m; the printed 1.5625 for y and 1.6129 for z are errata (seed-errata.md, 3).
    gains = np.array([ln.gain for ln in cal.lines])
    assert gains == pytest.approx([1.5625, 1.5873, 1.5949], abs=2e-3)
    assert abs(gains[1] - 1.5625) > 0.02 and abs(gains[2] - 1.6129) > 0.015
    assert cal.matrix == pytest.approx(np.diag(math.pi / 180 / m))
    assert cal.bias == pytest.approx(b)


def test_paper_calibration_is_what_the_c_core_sets_from_m_and_b(rng):
    from quetzal.paper import gyro_settings

    cal = calibrate(paper_records(rng, 0.16), "paper")
    settings = gyro_settings([ln.m for ln in cal.lines], [ln.b for ln in cal.lines])
    c_matrix = np.array([[settings.cal_matrix[i][j] for j in range(3)] for i in range(3)])
    assert c_matrix == pytest.approx(cal.matrix, rel=1e-6, abs=1e-9)
    assert [settings.cal_bias[i] for i in range(3)] == pytest.approx(cal.bias, rel=1e-6)


# ---------------------------------------------------------------------------------------------
# The full model

S_TRUE = np.array([[0.640, 0.004, -0.003], [-0.002, 0.630, 0.005], [0.003, -0.004, 0.627]])
B_TRUE = np.array([0.273, -0.090, 9.045])
FULL_RATES = (0.0, 20.0, -20.0, 40.0, -40.0, 0.0)


def full_records(rng, noise=0.3, s=S_TRUE, b=B_TRUE):
    return [table_record(rng, FULL_RATES, a, s, b, noise=noise, t0=100.0 * i, source=f"run-{a}")
            for i, a in enumerate(AXES)]


def test_full_model_recovers_known_scale_cross_axis_and_bias_within_its_standard_errors(rng):
    cal = calibrate(full_records(rng), "full")
    assert np.all(np.abs(cal.sensitivity - S_TRUE) < 4 * cal.sensitivity_se)
    assert np.all(np.abs(cal.bias - B_TRUE) < 4 * cal.bias_se)
    truth = np.linalg.inv(S_TRUE) * math.pi / 180
    assert np.all(np.abs(cal.matrix - truth) < 4 * cal.matrix_se)
    assert cal.residual_rms_dps < 0.1 and cal.residual_rms_ppm_fs == pytest.approx(1e6 * cal.residual_rms_dps / 40, rel=1e-4)


def test_full_model_standard_errors_cover_the_truth_at_the_normal_rate():
    # Over many seeds, (estimate - truth) / SE must look like N(0, 1): rms near 1 (not just "small").
    z_s, z_b, z_m = [], [], []
    truth_m = np.linalg.inv(S_TRUE) * math.pi / 180
    for seed in range(40):
        cal = calibrate(full_records(np.random.default_rng(seed), noise=1.0), "full")
        z_s.append((cal.sensitivity - S_TRUE) / cal.sensitivity_se)
        z_b.append((cal.bias - B_TRUE) / cal.bias_se)
        z_m.append((cal.matrix - truth_m) / cal.matrix_se)
    for z in (z_s, z_b, z_m):
        assert 0.85 < np.sqrt(np.mean(np.square(z))) < 1.15


def test_corrected_readings_reproduce_the_reference(rng):
    recs = full_records(rng, noise=0.0)
    cal = calibrate(recs, "full")
    for rec in recs:
        assert np.degrees(apply_calibration(cal, rec.raw)) == pytest.approx(rec.ref_dps, abs=1e-8)


def test_plateaus_at_an_adc_rail_are_left_out(rng):
    # Counts of a 10-bit ADC with 0.62 counts per deg/s about 418: +-40 deg/s stays inside, 1200 does not.
    rec = table_record(rng, (0, 20, -20, 40, 1200, 0), "x", COUNTS_PER_DPS * np.eye(3), ZERO_COUNTS * np.ones(3))
    clipped = GyroRecord(rec.t, rec.ref_dps, np.clip(rec.raw, 0, 1023), "counts", rails=(0, 1023))
    cal = calibrate(clipped, "paper")
    assert [p.saturated for p in cal.plateaus] == [False] * 4 + [True, False]
    assert not cal.used[4] and any("touch an ADC rail" in n for n in cal.notes)
    assert abs(cal.lines[0].m - COUNTS_PER_DPS) < 4 * cal.lines[0].m_se


def test_a_dead_axis_is_named_rather_than_inverted(rng):
    s_dead = S_TRUE.copy()
    s_dead[1] = 0.0  # the y reading holds its bias whatever the rate
    with pytest.raises(GyroCalibrationError, match="the y reading does not follow the rate"):
        calibrate(full_records(rng, s=s_dead), "full")
    with pytest.raises(GyroCalibrationError, match="the y reading does not follow the rate"):
        calibrate(full_records(rng, s=s_dead), "paper")


def orientation_records(rng, g_true, orientations):
    recs = []
    for k, up in enumerate(orientations):
        f = 9.80665 * np.asarray(up, float)
        for a in AXES:
            recs.append(table_record(rng, FULL_RATES, a, S_TRUE, B_TRUE, noise=0.3, force=(f, g_true),
                                     t0=1000.0 * k + 100.0 * AXES.index(a), source=f"{up}-{a}"))
    return recs


def test_g_sensitivity_is_recovered_from_six_orientations(rng):
    g_true = np.array([[0.02, -0.01, 0.005], [0.0, 0.015, -0.01], [0.01, 0.0, -0.02]])
    six = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    cal = calibrate(orientation_records(rng, g_true, six), "full")
    assert cal.g_sensitivity is not None
    assert np.all(np.abs(cal.g_sensitivity - g_true) < 4 * cal.g_sensitivity_se)
    assert np.all(np.abs(cal.bias - B_TRUE) < 4 * cal.bias_se)


def test_g_sensitivity_is_skipped_with_a_reason_for_one_orientation(rng):
    recs = orientation_records(rng, np.zeros((3, 3)), [(0, 0, -1)])
    cal = calibrate(recs, "full")
    assert cal.g_sensitivity is None
    assert any("g-sensitivity not fitted" in n and "1 orientation" in n for n in cal.notes)
    with pytest.raises(GyroCalibrationError, match="cannot fit the g-sensitivity"):
        calibrate(recs, "full", g_sensitivity="on")


@pytest.mark.parametrize("coeffs, degree", [([[0.03], [-0.02], [0.04]], 1),
                                            ([[0.03, 0.002], [-0.02, 0.001], [0.04, -0.003]], 2)])
def test_temperature_polynomial_degree_is_chosen_and_its_coefficients_recovered(rng, coeffs, degree):
    # Each run warms by 10 C; the rest plateaus at its ends see different temperatures.
    recs = [table_record(rng, FULL_RATES, a, S_TRUE, B_TRUE, noise=0.1, t0=100.0 * i, source=a,
                         temp=((10.0 * i + 15, 10.0 * i + 25), coeffs, 30.0)) for i, a in enumerate(AXES)]
    cal = calibrate(recs, "full")
    assert cal.temp_degree == degree
    # The fit is about its own reference temperature: compare the bias polynomial itself.
    temps = np.linspace(15, 45, 7)
    fitted = cal.bias + ((temps[:, None] - cal.temp_ref_c) ** np.arange(1, degree + 1)) @ cal.temp_coeffs.T
    truth = B_TRUE + ((temps[:, None] - 30.0) ** np.arange(1, degree + 1)) @ np.asarray(coeffs).T
    assert fitted == pytest.approx(truth, abs=0.05)
    assert any(f"degree {degree} chosen" in n for n in cal.notes)


def test_constant_temperature_gives_no_temperature_model(rng):
    recs = [table_record(rng, FULL_RATES, a, S_TRUE, B_TRUE, t0=100.0 * i, temp=((25.0, 25.0), [[0.0]] * 3, 25.0))
            for i, a in enumerate(AXES)]
    cal = calibrate(recs, "full")
    assert cal.temp_degree == 0 and any("no temperature model" in n for n in cal.notes)


# ---------------------------------------------------------------------------------------------
# A wandering bias (gyro_drift.py)

DRIFT_RATES = (0.0, 30.0, 60.0, 0.0, -30.0, -60.0, 0.0)


def walk_records(rng, q, noise=0.5, rate_hz=20.0, dwell_s=20.0, s=S_TRUE, b=B_TRUE):
    """One run per axis; every run's bias starts at ``b`` and random-walks with density ``q`` (raw/sqrt(s))."""
    recs = []
    for i, a in enumerate(AXES):
        rec = table_record(rng, DRIFT_RATES, a, s, b, dwell_s=dwell_s, rate_hz=rate_hz, noise=noise, t0=500.0 * i,
                           source=f"walk-{a}")
        steps = q * math.sqrt(1.0 / rate_hz) * rng.standard_normal(rec.raw.shape)
        steps[0] = 0.0  # the walk starts at the turn-on bias on the first sample
        recs.append(GyroRecord(rec.t, rec.ref_dps, rec.raw + np.cumsum(steps, axis=0), "deg/s", source=rec.source))
    return recs


def test_block_covariances_are_the_brute_force_means_of_the_wiener_covariance(rng):
    from quetzal.calib.gyro_drift import make_blocks

    rec = walk_records(rng, 0.0)[0]
    items = [(0, rec, k, p) for k, p in enumerate(find_plateaus(rec))]
    blocks = make_blocks(items, block_s=3.0)
    row = 0
    for _, _, k, p in items:  # each plateau's samples, split as make_blocks splits them
        idx = np.flatnonzero((rec.t >= p.t_start_s) & (rec.t <= p.t_end_s))
        for part in np.array_split(idx, int(np.sum(blocks.plateau == k))):
            tau = rec.t[part] - rec.t[0]
            assert blocks.c[row] == pytest.approx(tau.mean(), rel=1e-12)
            assert blocks.d[row] == pytest.approx(np.minimum.outer(tau, tau).mean(), rel=1e-12)
            assert blocks.n[row] == len(part)
            row += 1
    assert row == len(blocks.n) and row > 2 * len(items)


def test_drift_fit_follows_a_random_walk_that_the_constant_bias_fit_mistakes_for_scale(rng):
    # 0.08 raw/sqrt(s) moves the bias by ~0.8 over a 140 s run, against 0.006 of white noise on a plateau mean.
    recs = walk_records(rng, 0.08)
    drift, constant = calibrate(recs, "full"), calibrate(recs, "full", drift="off")
    assert np.all(np.abs(drift.sensitivity - S_TRUE) < 4 * drift.sensitivity_se)
    assert np.all(np.abs(drift.bias - B_TRUE) < 4 * drift.bias_se)
    err_drift = np.abs(drift.sensitivity - S_TRUE).max()
    err_constant = np.abs(constant.sensitivity - S_TRUE).max()
    assert err_drift < 0.5 * err_constant
    note = next(n for n in drift.notes if n.startswith("bias model"))
    assert "random walk" in note and "turn-on" in note


def test_drift_fit_estimates_the_walk_and_its_standard_errors_cover_the_truth():
    z_s, z_b, q_est = [], [], []
    q = 0.03
    for seed in range(16):
        cal = calibrate(walk_records(np.random.default_rng(100 + seed), q), "full")
        z_s.append((cal.sensitivity - S_TRUE) / cal.sensitivity_se)
        z_b.append((cal.bias - B_TRUE) / cal.bias_se)
        note = next(n for n in cal.notes if n.startswith("bias model"))
        walk = note.split("random walk ")[1].split(" per")[0]
        q_est.append([float(v) for v in walk.split(", ")] * np.abs(np.diag(cal.sensitivity)))  # back to raw units
    for z in (z_s, z_b):
        assert 0.75 < np.sqrt(np.mean(np.square(z))) < 1.25
    assert np.mean(q_est) == pytest.approx(q, rel=0.15)


def test_without_a_walk_the_drift_fit_is_the_least_squares_fit(rng):
    recs = walk_records(rng, 0.0)
    drift, constant = calibrate(recs, "full"), calibrate(recs, "full", drift="off")
    assert np.all(np.abs(drift.sensitivity - constant.sensitivity) < 0.3 * constant.sensitivity_se)
    assert np.all(np.abs(drift.bias - constant.bias) < 0.3 * constant.bias_se)
    assert drift.sensitivity_se == pytest.approx(constant.sensitivity_se, rel=0.2)


def test_an_insignificant_g_sensitivity_is_left_out_with_its_p_values(rng):
    six = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    cal = calibrate(orientation_records(rng, np.zeros((3, 3)), six), "full")
    assert cal.g_sensitivity is None
    assert any("not significant (Wald p =" in n for n in cal.notes)
    assert calibrate(orientation_records(rng, np.zeros((3, 3)), six), "full", g_sensitivity="on").g_sensitivity is not None


def test_an_unknown_drift_mode_is_refused(rng):
    with pytest.raises(GyroCalibrationError, match="drift must be auto or off"):
        calibrate(full_records(rng), "full", drift="kalman")


# ---------------------------------------------------------------------------------------------
# The simulator's rate table

SHORT_PROFILE = [{"t_s": 0.0, "rate_dps": 0.0}, {"t_s": 5.0, "rate_dps": 10.0}, {"t_s": 10.0, "rate_dps": 20.0}]


def table_scenario(axis="x", gyro=None, seed=11, profile=SHORT_PROFILE, duration=15.0):
    return sim.parse_scenario({
        "scenario": {"duration_s": duration, "seed": seed},
        "mount": {"kind": "rate_table", "table_axis_body": axis, "profile": profile},
        "sensors": {"gyro": gyro or {}},
        "firmware": {"rate_hz": 100.0, "estimator": "paper"}}, f"table-{axis}")


def sim_record(tmp_path, scenario):
    path = tmp_path / f"{scenario.name}-{scenario.seed}.npz"
    sim.run(scenario).save(path)
    return read_sim_log(path), path


def test_plateaus_of_a_simulated_rate_table_run_are_the_profile_steps(tmp_path):
    rec, _ = sim_record(tmp_path, table_scenario())
    plateaus = find_plateaus(rec)
    assert [p.kind for p in plateaus] == ["rest", "x", "x"]
    for p, (start, end), rate in zip(plateaus, [(0, 5), (5, 10), (10, 15)], (0.0, 10.0, 20.0)):
        assert p.ref_dps == pytest.approx([rate, 0, 0], abs=0.2)
        assert start + 0.5 <= p.t_start_s and p.t_end_s <= end - 0.5 + 0.02  # the step is seen one tick late
        assert p.t_end_s - p.t_start_s > 2.0


def quantisation_bound(rates, counts_error):
    """Largest slope and intercept errors of a line fit when each point is off by up to counts_error."""
    x = np.asarray(rates, float)
    c = (x - x.mean()) / np.sum((x - x.mean()) ** 2)  # slope = c . y
    d = 1 / len(x) - x.mean() * c                    # intercept = d . y
    return np.sum(np.abs(c)) * counts_error, np.sum(np.abs(d)) * counts_error


def to_reading(m_counts, b_counts):
    """A fit in counts to the reading's deg/s through the nominal chain (docs/sensors.md)."""
    return m_counts / COUNTS_PER_DPS, (b_counts - ZERO_COUNTS) / COUNTS_PER_DPS


def test_paper_fit_of_a_simulated_run_finds_the_simulated_gyro_within_the_adc_quantisation(tmp_path):
    rec, _ = sim_record(tmp_path, table_scenario())  # the default gyro: the paper's m and b
    cal = calibrate(rec, "paper")
    assert cal.axes == "x"
    m, b = to_reading(cal.lines[0].m, cal.lines[0].b)
    # Half a count per plateau mean (a mean of rounded values is off by at most that), plus 4 sigma of
    # the noise on a plateau mean (0.5 deg/s per sample over 400 samples) and 3 sigma of the bias random
    # walk (0.005 deg/s/sqrt(s) over 15 s).
    per_point = 0.5 + COUNTS_PER_DPS * (4 * 0.5 / math.sqrt(400) + 3 * 0.005 * math.sqrt(15))
    dm, db = quantisation_bound([0, 10, 20], per_point)
    assert abs(m - PAPER_M[0]) <= dm / COUNTS_PER_DPS and abs(b - PAPER_B[0]) <= db / COUNTS_PER_DPS
    assert np.isnan(cal.matrix[1, 1]) and np.isfinite(cal.bias[1])  # y and z never turn: scale not calibrated


def test_paper_fit_of_a_dithered_simulated_run_is_much_tighter(tmp_path):
    # 0.2 deg/s/sqrt(Hz) at 100 Hz is 1.2 counts rms: enough noise to average the quantisation away,
    # so the error is the noise of the plateau means, propagated through the line fit.
    gyro = {"noise_density": 0.2, "bias_rw_density": 0.0}
    profile = [{"t_s": 4.0 * k, "rate_dps": 10.0 * k} for k in range(6)]
    rec, _ = sim_record(tmp_path, table_scenario(gyro=gyro, profile=profile, duration=24.0))
    cal = calibrate(rec, "paper")
    pts = [p for p in cal.plateaus if p.kind in ("rest", "x")]
    x, sem = np.array([p.ref_dps[0] for p in pts]), np.array([p.raw_sem[0] for p in pts])
    c = (x - x.mean()) / np.sum((x - x.mean()) ** 2)
    d = 1 / len(x) - x.mean() * c
    m, b = to_reading(cal.lines[0].m, cal.lines[0].b)
    assert abs(m - PAPER_M[0]) < 4 * np.sqrt(np.sum((c * sem) ** 2)) / COUNTS_PER_DPS
    assert abs(b - PAPER_B[0]) < 4 * np.sqrt(np.sum((d * sem) ** 2)) / COUNTS_PER_DPS
    assert abs(m - PAPER_M[0]) < 0.01  # against 0.08 for the bound of the undithered run above


def test_full_model_finds_the_simulated_misalignment_in_counts(tmp_path):
    mis = [[0.0, 0.005, -0.004], [-0.003, 0.0, 0.006], [0.004, -0.005, 0.0]]
    gyro = {"noise_density": 0.2, "bias_rw_density": 0.0, "misalignment": mis}
    profile = [{"t_s": 4.0 * k, "rate_dps": r} for k, r in enumerate((0, 30, -30, 60, -60, 0))]
    recs = [sim_record(tmp_path, table_scenario(a, gyro, seed=20 + i, profile=profile, duration=24.0))[0]
            for i, a in enumerate(AXES)]
    cal = calibrate(recs, "full")
    s_true = COUNTS_PER_DPS * np.diag(PAPER_M) @ (np.eye(3) + np.array(mis))
    assert np.all(np.abs(cal.sensitivity - s_true) < 4 * cal.sensitivity_se)
    assert np.all(np.abs(cal.bias - (ZERO_COUNTS + COUNTS_PER_DPS * PAPER_B)) < 4 * cal.bias_se)
    assert any("3 orientation(s)" in n for n in cal.notes)  # x, y, z up: G not separable from the bias
    # The counts calibration in the firmware's reading units (docs/calibration.md), then the C core's
    # conversion of the logged counts: the table rate again, to within the noise of one sample.
    from quetzal.paper import convert_counts, gyro_settings

    c, z = 3.3 / 1023 / 0.002, 1.35 / 0.002
    settings = gyro_settings()
    for i in range(3):
        settings.cal_bias[i] = c * cal.bias[i] - z
        for j in range(3):
            settings.cal_matrix[i][j] = cal.matrix[i, j] / c
    rec = recs[1]
    _, rate = convert_counts(rec.raw[::5].astype(np.uint16), settings)
    err = np.degrees(rate) - rec.ref_dps[::5]
    assert np.all(np.abs(err.mean(axis=0)) < 4 * err.std(axis=0) / math.sqrt(len(err)))
    assert np.all(err.std(axis=0) < 1.2 * 2.0 / PAPER_M)  # 2 deg/s of noise per reading, over the scale


def test_full_model_in_readings_drives_the_c_core_to_the_table_rate(tmp_path, rng):
    from quetzal.paper import convert_counts, gyro_settings

    recs = full_records(rng, noise=0.3)
    cal = calibrate(recs, "full")
    settings = gyro_settings()
    for i in range(3):
        settings.cal_bias[i] = cal.bias[i]
        for j in range(3):
            settings.cal_matrix[i][j] = cal.matrix[i, j]
    # Plateau readings -> counts through the nominal chain -> the firmware's conversion.
    rest_and_40 = np.array([[0, 0, 0], [40, 0, 0], [0, -40, 0], [0, 0, 40]], float)
    counts = np.rint(ZERO_COUNTS + COUNTS_PER_DPS * (rest_and_40 @ S_TRUE.T + B_TRUE)).astype(np.uint16)
    _, rate = convert_counts(counts, settings)
    # Half a count on each axis (0.8 deg/s of reading) becomes up to 1.3 deg/s of rate, plus the fit's error.
    assert np.degrees(rate) == pytest.approx(rest_and_40, abs=0.5 / COUNTS_PER_DPS / PAPER_M.min() + 0.1)


# ---------------------------------------------------------------------------------------------
# The static bias


def test_static_bias_of_still_data_is_the_mean(rng):
    gyr = np.array([0.3, -0.1, 9.0]) + rng.normal(0, 0.3, (1000, 3))
    res = static_bias(gyr, 100.0)
    assert res.success and res.attempts == 1 and res.reason == ""
    assert res.bias_dps == pytest.approx([0.3, -0.1, 9.0], abs=4 * 0.3 / math.sqrt(200))


def test_static_bias_retries_until_the_motion_stops(rng):
    t = np.arange(1000) / 100.0
    gyr = rng.normal(0, 0.3, (1000, 3))
    gyr[:, 0] += np.where(t < 4.0, 20 * np.sin(2 * np.pi * t), 0.0)  # handled for the first 4 s
    res = static_bias(gyr, 100.0)
    assert res.success and res.attempts == 3 and res.window_start_s == pytest.approx(4.0)


def test_static_bias_of_moving_data_fails_after_the_retries_with_a_reason(rng):
    t = np.arange(2000) / 100.0
    gyr = rng.normal(0, 0.3, (2000, 3)) + np.stack([10 * np.sin(t), 0 * t, 0 * t], axis=1)
    res = static_bias(gyr, 100.0, retries=3)
    assert not res.success and res.attempts == 4 and np.all(np.isnan(res.bias_dps))
    assert "no still window in 4 attempt(s)" in res.reason and "moving: x" in res.reason


def test_static_bias_range_check_catches_a_single_bump(rng):
    gyr = rng.normal(0, 0.3, (200, 3))
    gyr[50, 1] += 8.0  # barely moves the std, but one sample strays 8 deg/s
    res = static_bias(gyr, 100.0, retries=0)
    assert not res.success and res.attempts == 1 and "moving: y" in res.reason and "range" in res.reason


def test_static_bias_reports_too_little_data_and_refuses_bad_arguments():
    res = static_bias(np.zeros((150, 3)), 100.0)
    assert not res.success and res.attempts == 0 and "only 1.5 s of data" in res.reason
    for kwargs in ({"rate_hz": 0.0}, {"rate_hz": 100.0, "window_s": -1}, {"rate_hz": 100.0, "retries": -1},
                   {"rate_hz": 100.0, "still_threshold_dps": float("nan")}):
        with pytest.raises(ValueError):
            static_bias(np.zeros((150, 3)), **kwargs)
    with pytest.raises(ValueError, match="shape"):
        static_bias(np.zeros((150, 2)), 100.0)


# ---------------------------------------------------------------------------------------------
# The command line


def test_cli_writes_the_json_document_with_every_field(tmp_path, capsys, rng):
    paths = [write_csv(tmp_path / f"{r.source}.csv", r) for r in full_records(rng)]
    out = tmp_path / "gyro.json"
    code, text, err = run_cli(capsys, *paths, "--out", out, "--sensor-id", "imu-7", "--plot", tmp_path / "g.png")
    assert code == 0, err
    assert "residual rms" in text and f"wrote {out}" in text
    doc = json.loads(out.read_text())
    for key in ("model", "raw_unit", "bias", "bias_se", "matrix", "matrix_se", "sensitivity", "sensitivity_se",
                "residual_rms_dps", "residual_rms_ppm_fs", "plateaus", "sensor_id", "date", "sample_rate_hz",
                "format_version", "g_sensitivity", "temperature", "notes", "sources"):
        assert key in doc, key
    assert doc["format_version"] == 1 and doc["model"] == "full" and doc["raw_unit"] == "deg/s"
    assert doc["sensor_id"] == "imu-7" and doc["date"] == datetime.date.today().isoformat()
    assert doc["sample_rate_hz"] == pytest.approx(20.0)
    assert len(doc["plateaus"]) == 18 and {"ref_dps", "raw_mean", "raw_sem", "kind", "used"} <= set(doc["plateaus"][0])
    # The firmware's convention: omega = matrix @ (raw - bias).
    p = doc["plateaus"][3]
    omega = np.array(doc["matrix"]) @ (np.array(p["raw_mean"]) - doc["bias"])
    assert np.degrees(omega) == pytest.approx(p["ref_dps"], abs=0.2)
    assert (tmp_path / "g.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_json_to_stdout_and_the_paper_model_on_a_simulator_log(tmp_path, capsys):
    _, path = sim_record(tmp_path, table_scenario())
    code, text, err = run_cli(capsys, path, "--model", "paper", "--json")
    assert code == 0, err
    doc = json.loads(text)
    assert doc["raw_unit"] == "counts" and doc["calibrated_axes"] == "x" and doc["paper_fit"][0]["axis"] == "x"
    assert doc["matrix"][1][1] is None  # NaN: y never turned


def test_cli_never_overwrites_without_force(tmp_path, capsys, rng):
    paths = [write_csv(tmp_path / f"{r.source}.csv", r) for r in full_records(rng)]
    out = tmp_path / "gyro.json"
    out.write_text("keep me")
    code, _, err = run_cli(capsys, *paths, "--out", out)
    assert code == 2 and "exists" in err and "--force" in err and out.read_text() == "keep me"
    code, _, err = run_cli(capsys, *paths, "--out", out, "--force")
    assert code == 0 and json.loads(out.read_text())["format_version"] == 1


def bad_csv(tmp_path, rng, name, mutate):
    rec = table_record(rng, FULL_RATES, "x", S_TRUE, B_TRUE)
    path = write_csv(tmp_path / f"{name}.csv", rec)
    lines = path.read_text().splitlines()
    path.write_text("\n".join(mutate(lines)) + "\n")
    return path


def _set_cell(lines, row, col, value):
    cells = lines[row].split(",")
    cells[lines[0].split(",").index(col)] = value
    return lines[:row] + [",".join(cells)] + lines[row + 1:]


def _set_column(lines, col, change):
    for row in range(1, len(lines)):
        lines = _set_cell(lines, row, col, change(lines[row].split(",")[lines[0].split(",").index(col)]))
    return lines


BAD_CSV = {
    "missing": (lambda ls: [ls[0].replace("raw_y", "raw_q")] + ls[1:], "missing column(s) raw_y"),
    "nan": (lambda ls: _set_cell(ls, 40, "raw_z", "nan"), "line 41, column raw_z: nan"),
    "text": (lambda ls: _set_cell(ls, 12, "ref_y", "fast"), "line 13, column ref_y: 'fast' is not a number"),
    "empty-cell": (lambda ls: _set_cell(ls, 9, "t", ""), "line 10, column t: empty"),
    "time": (lambda ls: ls[:30] + [ls[31], ls[30]] + ls[32:], "time is not increasing at line 32"),
    "fields": (lambda ls: ls[:5] + [ls[5] + ",1"] + ls[6:], "line 6 has 8 fields"),
    "header-only": (lambda ls: ls[:1], "0 data row(s)"),
    "still": (lambda ls: _set_column(ls, "ref_x", lambda v: "0"), "the reference never moves"),
    "short": (lambda ls: ls[:25], "too few plateaus: none found"),
    "two-plateaus": (lambda ls: ls[:241], "too few plateaus for the x axis: 2"),
    "ramp": (lambda ls: ls[:1] + [f"{k / 20},{max(0, k / 20 - 3)},0,0,0.1,0.2,0.3" for k in range(400)],
             "the reference moves but never holds a rate"),  # 3 s at rest, then a steady ramp
    "mixed": (lambda ls: _set_column(ls, "raw_x", lambda v: str(round(float(v)))),
              "mixed units: raw_x holds whole numbers"),
}


@pytest.mark.parametrize("name", sorted(BAD_CSV))
def test_cli_bad_csv_gives_one_line_and_exit_2(tmp_path, capsys, rng, name):
    mutate, message = BAD_CSV[name]
    path = bad_csv(tmp_path, rng, name, mutate)
    code, out, err = run_cli(capsys, path, "--model", "paper")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("quetzal calibrate gyro: error: ") and message in err, err


def test_cli_other_bad_inputs_give_one_line_and_exit_2(tmp_path, capsys, rng):
    one_axis = write_csv(tmp_path / "x.csv", table_record(rng, FULL_RATES, "x", S_TRUE, B_TRUE))
    three = [write_csv(tmp_path / f"{r.source}.csv", r) for r in full_records(rng)]
    free = tmp_path / "free.npz"
    sim.run(sim.parse_scenario({"scenario": {"duration_s": 0.5}, "firmware": {"rate_hz": 50.0}}, "free")).save(free)
    rate_table = sim_record(tmp_path, table_scenario())[1]
    (tmp_path / "junk.npz").write_bytes(b"PK\x03\x04 not really a zip")
    cases = [
        ([tmp_path / "absent.csv"], "cannot read it"),
        ([one_axis], "needs turning about all three axes; the data turns about x only"),
        ([free], "'free' mount has no reference rate"),
        ([tmp_path / "junk.npz"], "not a quetzal sim log"),
        ([rate_table, one_axis], "mixed units: the logs' readings are in counts and deg/s"),
        ([rate_table, "--raw-unit", "deg/s"], "mixed units"),
        ([one_axis, "--tolerance", "-1"], "argument --tolerance"),
        ([one_axis, "--model", "best"], "argument --model"),
        ([one_axis, "--min-plateau", "1", "--settle", "0.5"], "must exceed twice the settling margin"),
        ([*three, "--temp-degree", "2"], "needs a temp_c column"),
        ([*three, "--g-sensitivity", "on"], "cannot fit the g-sensitivity: the log has no specific force"),
        ([one_axis, "--out", tmp_path / "no" / "such" / "dir.json"], "its folder does not exist"),
    ]
    for argv, message in cases:
        code, out, err = run_cli(capsys, *argv)
        assert code == 2 and out == "", argv
        assert err.count("\n") == 1 and message in err and "Traceback" not in err, (argv, err)


def test_cli_drift_off_is_the_constant_bias_fit(tmp_path):
    """`--drift off` reaches the fit: its JSON records the setting, and a bad value is a usage error."""
    import json as _json

    from quetzal.cli import main

    log = tmp_path / "table.csv"
    t = np.arange(0.0, 60.0, 0.01)
    ref = np.where(t < 15, 0.0, np.where(t < 30, 20.0, np.where(t < 45, 50.0, 100.0)))
    rng = np.random.default_rng(3)
    raw = 0.64 * ref + 0.273 + rng.normal(0.0, 0.05, t.size)
    rows = ["t,ref_x,ref_y,ref_z,raw_x,raw_y,raw_z"]
    rows += [f"{a:.3f},{r:.1f},0,0,{x:.5f},0.1,-0.2" for a, r, x in zip(t, ref, raw)]
    log.write_text("\n".join(rows) + "\n")
    out = tmp_path / "cal.json"
    assert main(["calibrate", "gyro", str(log), "--model", "paper", "--drift", "off", "--out", str(out)]) == 0
    assert _json.loads(out.read_text())["settings"]["drift"] == "off"
    assert main(["calibrate", "gyro", str(log), "--drift", "sideways"]) == 2
