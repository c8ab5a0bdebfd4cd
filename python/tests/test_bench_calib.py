"""quetzal bench calib: the error metrics on known matrices, the simulated truth, one small run."""

import importlib.util

import numpy as np
import pytest

from quetzal import sim
from quetzal.bench import calib
from quetzal.calib import read_sim_log


def test_output_errors_recover_a_known_error_matrix_and_bias():
    s_true = np.diag([0.4, 0.39, 0.388]) @ np.array([[1, 0.004, -0.003], [0.005, 1, 0.006], [-0.004, 0.003, 1]])
    e = np.array([[2e-4, -1e-4, 3e-5], [5e-5, -3e-4, 2e-4], [-7e-5, 1e-4, 1e-4]])
    beta = np.array([0.01, -0.02, 0.005])
    # A calibration whose output is (I + E) omega - beta: inv(S') S = I + E, inv(S') (b' - b) = beta.
    s_est = s_true @ np.linalg.inv(np.eye(3) + e)
    b_true = np.array([418.5, 419.0, 424.0])
    b_est = b_true + s_est @ beta
    got = calib.output_errors(s_est, b_est, s_true, b_true)
    np.testing.assert_allclose(got.scale_pct, 100 * np.diag(e), atol=1e-12)
    np.testing.assert_allclose(got.bias_dps, beta, atol=1e-12)
    np.testing.assert_allclose(got.misalignment_mrad, 1000 * (e - np.diag(np.diag(e))), atol=1e-9)


def test_a_perfect_calibration_has_no_error():
    s, b = calib.true_model()
    got = calib.output_errors(s, b, s, b)
    assert np.allclose(got.scale_pct, 0) and np.allclose(got.bias_dps, 0) and np.allclose(got.misalignment_mrad, 0)


def test_summary_pools_axes_and_seeds_and_judges_the_worst():
    a = calib.Errors(np.array([0.01, -0.04, 0.0]), np.array([0.001, 0.0, -0.002]), np.full((3, 3), 0.05))
    b = calib.Errors(np.array([0.06, 0.0, 0.0]), np.array([0.0, 0.0, 0.0]), np.eye(3) * 9.0)  # diagonal ignored
    rms, worst, met = calib.summarize([a, b])
    assert worst == pytest.approx({"scale_pct": 0.06, "bias_dps": 0.002, "misalignment_mrad": 0.05})
    assert rms["scale_pct"] == pytest.approx(np.sqrt((0.01**2 + 0.04**2 + 0.06**2) / 6))
    assert rms["misalignment_mrad"] == pytest.approx(np.sqrt(6 * 0.05**2 / 12))
    assert met == {"scale_pct": False, "bias_dps": True, "misalignment_mrad": True}


def test_true_model_is_the_analog_chain_of_docs_sensors():
    s, b = calib.true_model()
    rate = np.array([10.0, -20.0, 30.0])
    m = np.array(calib.TRUE_MISALIGNMENT)
    reading = np.array(calib.TRUE_SCALE) * (rate + m @ rate) + np.array(calib.TRUE_BIAS_DPS)
    counts = (1.35 + 0.002 * reading) / 3.3 * 1023
    np.testing.assert_allclose(s @ rate + b, counts, rtol=1e-12)


def test_the_in_memory_record_is_what_read_sim_log_reads(tmp_path):
    data = calib.scenario("-y", 5, rate_hz=50.0)
    data["scenario"]["duration_s"] = 4.0
    sc = sim.parse_scenario(data, "test")
    log = sim.run(sc)
    log.save(tmp_path / "log.npz")
    want, got = read_sim_log(tmp_path / "log.npz"), calib.record_from_log(log, sc, "x")
    for name in ("t", "ref_dps", "raw", "temp_c", "force_mps2"):
        np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=0, atol=1e-12)
    assert got.rails == want.rails and got.raw_unit == want.raw_unit


@pytest.mark.skipif(importlib.util.find_spec("imucal") is None, reason="imucal is not installed")
@pytest.mark.parametrize("protocol, kept_s, spread_dps, loose", [
    ("legacy", 29.0, np.sqrt(2 * (20**2 + 50**2 + 100**2)), (0.15, 0.03, 1.5)),
    ("recommended", 27.7, np.sqrt(4 * (150**2 + 300**2 + 600**2)), (0.02, 0.015, 0.2)),
])
def test_one_white_noise_seed_lands_near_the_truth_for_both_methods(protocol, kept_s, spread_dps, loose):
    r = calib.run(seeds=1, configs=("white",), protocol=protocol)
    # The white-noise floor of docs/benchmarks.md, which the fit's own standard errors must predict: 0.684
    # count per sample (noise and quantisation) over the kept samples of a plateau at 400 Hz, over the rate
    # spread about each axis (both mountings; legacy turns one way on each), over 0.63 x 0.62 count per deg/s.
    floor_mrad = 1000 * 0.684 / np.sqrt(kept_s * 400) / spread_dps / (0.63 * 1023 / 3.3 * 0.002)
    assert r.configs[0].methods["quetzal"].expected["misalignment_mrad"] == pytest.approx(floor_mrad, rel=0.3)
    for name in ("quetzal", "imucal"):
        worst = r.configs[0].methods[name].worst
        # Loose: a few times that floor.
        got = (worst["scale_pct"], worst["bias_dps"], worst["misalignment_mrad"])
        assert all(g < limit for g, limit in zip(got, loose)), (name, got)


def test_predicted_errors_of_a_diagonal_sensor_are_the_standard_errors_over_the_scales():
    s = np.diag([0.4, 0.5, 0.25])
    s_se = np.array([[1e-4, 2e-4, 3e-4], [4e-4, 5e-4, 6e-4], [7e-4, 8e-4, 9e-4]])
    got = calib.predicted_errors(s, s_se, np.array([1e-3, 2e-3, 3e-3]))
    np.testing.assert_allclose(got.scale_pct, 100 * np.diag(s_se) / np.diag(s), rtol=1e-12)
    np.testing.assert_allclose(got.misalignment_mrad, 1000 * (s_se / np.diag(s)[:, None]) * (1 - np.eye(3)), rtol=1e-12)
    np.testing.assert_allclose(got.bias_dps, [1e-3 / 0.4, 2e-3 / 0.5, 3e-3 / 0.25], rtol=1e-12)
