"""The gyro latency calibration: the delay of a simulated gyro's low-pass found again on the rate table,
the fit's maths on signals with a known delay, the command, and the estimator setting in the parameter file."""

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quetzal import sim
from quetzal.calib import GyroRecord, read_sim_log
from quetzal.calib.latency import LatencyError, calibrate_latency, latency_setting, measure_delay
from quetzal.cli import main

ROOT = Path(__file__).resolve().parents[2]
RATE_HZ = 400.0
# Plateaus of 1.5 s with steps of 40 to 240 deg/s, both ways: each step shows the delay.
PROFILE = [{"t_s": 1.5 * k, "rate_dps": r} for k, r in enumerate((0, 80, -40, 120, 0, -80, 40, -120, 0, 80))]


def group_delay_s(bandwidth_hz: float) -> float:
    """The low-frequency group delay of a continuous one-pole, 1/(2 pi f): the simulated sensor's
    filter is the continuous one sampled (qs_imu.h), so it does not depend on the sample rate."""
    return 0.0 if bandwidth_hz == 0 else 1.0 / (2.0 * math.pi * bandwidth_hz)


def table_run(bandwidth_hz=0.0, seed=7, profile=PROFILE, rate_hz=RATE_HZ):
    """scenarios/paper-rate-table.toml at rate_hz with ``profile`` and a gyro of that bandwidth."""
    data = tomllib.loads((ROOT / "scenarios" / "paper-rate-table.toml").read_text())
    data["scenario"].update(seed=seed, duration_s=profile[-1]["t_s"] + 1.5)
    data["mount"]["profile"] = profile
    data["firmware"]["rate_hz"] = rate_hz
    data["sensors"] = {"gyro": {"bandwidth_hz": bandwidth_hz}}
    return sim.parse_scenario(data, f"latency-{bandwidth_hz:g}")


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("latency")
    paths = {}
    for bw in (0.0, 50.0, 20.0):
        paths[bw] = folder / f"bw{bw:g}.npz"
        sim.run(table_run(bw)).save(paths[bw])
    const = folder / "constant.npz"
    sim.run(table_run(profile=[{"t_s": 0.0, "rate_dps": 50.0}, {"t_s": 4.0, "rate_dps": 50.0}])).save(const)
    paths["constant"] = const
    return paths


def test_a_gyro_without_a_filter_shows_no_delay(logs):
    cal = calibrate_latency([read_sim_log(logs[0.0])])
    assert cal.delay_se_s < 0.5e-3
    assert abs(cal.delay_s) <= 3 * cal.delay_se_s
    assert cal.latency_s == 0.0  # within half a sample, which the estimator's integration covers
    assert cal.sample_rate_hz == pytest.approx(RATE_HZ)


@pytest.mark.parametrize("bandwidth_hz", [50.0, 20.0])
def test_the_delay_is_the_one_pole_group_delay(logs, bandwidth_hz):
    cal = calibrate_latency([read_sim_log(logs[bandwidth_hz])])
    lg = cal.logs[0]
    expected = group_delay_s(bandwidth_hz)  # 3.18 ms at 50 Hz, 7.96 ms at 20 Hz
    assert cal.delay_se_s < 0.5e-3
    assert abs(cal.delay_s - expected) <= 3 * cal.delay_se_s, (cal.delay_s, expected, cal.delay_se_s)
    assert lg.axis == lg.reference_axis == "x" and len(lg.steps) == 9
    # The default gyro x: scale 0.64 of 2 mV per deg/s on 3.3 V / 1023 counts.
    assert lg.scale == pytest.approx(0.64 * 0.002 * 1023 / 3.3, rel=0.01)
    assert cal.latency_s == pytest.approx(cal.delay_s - 0.5 / RATE_HZ, abs=1e-12)


def synthetic(rng, delay_s, noise, rate_hz=400.0, scale=2.5, offset=-7.0):
    """A reference of smooth steps (tanh, 40 ms wide) and a reading that is that reference delay_s later."""
    t = np.arange(0.0, 12.0, 1.0 / rate_hz)
    ref_at = lambda s: sum(h * (1 + np.tanh((s - t0) / 0.04)) / 2  # noqa: E731
                           for t0, h in ((1.5, 60.0), (4.0, -90.0), (6.5, 50.0), (9.0, -40.0), (10.5, 70.0)))
    ref = np.zeros((len(t), 3))
    ref[:, 1] = ref_at(t)
    raw = np.zeros((len(t), 3))
    raw[:, 1] = scale * ref_at(t - delay_s) + offset + noise * rng.standard_normal(len(t))
    return GyroRecord(t, ref, raw, "deg/s", source="synthetic")


def test_a_known_pure_delay_is_found_to_a_fraction_of_a_sample():
    rec = synthetic(np.random.default_rng(1), 3.7e-3, noise=0.0)
    lg = measure_delay(rec)
    # Only the linear interpolation of the reference separates the model from the truth.
    assert lg.axis == "y" and lg.delay_s == pytest.approx(3.7e-3, abs=2e-6)
    assert lg.scale == pytest.approx(2.5, rel=1e-4) and lg.offset == pytest.approx(-7.0, abs=1e-3)
    negative = measure_delay(synthetic(np.random.default_rng(1), -2.2e-3, noise=0.0))
    assert negative.delay_s == pytest.approx(-2.2e-3, abs=2e-6)
    assert latency_setting(negative.delay_s, 400.0) == 0.0


def test_the_stated_uncertainty_matches_the_scatter_over_seeds():
    rng = np.random.default_rng(2024)
    fits = [measure_delay(synthetic(rng, 1.3e-3, noise=2.0)) for _ in range(30)]
    z = np.array([(f.delay_s - 1.3e-3) / f.delay_se_s for f in fits])
    # 30 samples: the standard deviation of z is 1 within about +-0.26 at 2 sigma (the reported
    # uncertainty is the larger of two estimates, so it may run a little high, never much low).
    assert 0.6 < np.std(z) < 1.26 and abs(np.mean(z)) < 0.5
    spread, fit = np.array([f.se_spread_s for f in fits]), np.array([f.se_fit_s for f in fits])
    assert np.median(spread / fit) == pytest.approx(1.0, abs=0.35)  # two estimates of one thing


def test_latency_setting_takes_off_half_a_sample_and_stays_in_range():
    assert latency_setting(4e-3, 400.0) == pytest.approx(2.75e-3)
    assert latency_setting(1e-3, 400.0) == 0.0
    assert latency_setting(0.5, 100.0) == 0.1  # EST_LATENCY's maximum


def test_logs_combine_and_must_share_a_rate(logs, tmp_path):
    a, b = read_sim_log(logs[50.0]), read_sim_log(logs[50.0])
    one = calibrate_latency([a])
    both = calibrate_latency([a, b])  # the same log twice: the same delay, sqrt(2) more certain
    assert both.delay_s == pytest.approx(one.delay_s) and both.delay_se_s == pytest.approx(one.delay_se_s / 2**0.5)
    slow = tmp_path / "slow.npz"
    sim.run(table_run(50.0, rate_hz=200.0)).save(slow)
    with pytest.raises(LatencyError, match="different sample rates"):
        calibrate_latency([a, read_sim_log(slow)])


def test_a_bandwidth_at_or_past_nyquist_is_refused_with_one_line():
    with pytest.raises(sim.ScenarioError) as info:
        sim.run(table_run(200.0))
    assert "gyro.bandwidth_hz" in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(sim.ScenarioError, match="bandwidth_hz"):
        table_run(-1.0)


def quetzal(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def gyro_calibration(folder: Path) -> Path:
    """A gyro calibration document of `quetzal calibrate gyro`'s form (its values do not matter here)."""
    path = folder / "gyro.json"
    path.write_text(json.dumps({"format_version": 1, "kind": "gyro_calibration", "model": "full",
                                "raw_unit": "counts", "matrix": np.diag([0.027] * 3).tolist(), "bias": [419.0] * 3}))
    return path


def test_cli_writes_the_result_and_params_carries_it_to_the_firmware(logs, tmp_path, capsys):
    out, png = tmp_path / "latency.json", tmp_path / "latency.png"
    code, text, err = quetzal(capsys, "calibrate", "latency", logs[20.0], "--out", out, "--plot", png)
    assert code == 0, err
    assert "latency_s = max(0, d - T/2)" in text and png.stat().st_size > 10_000
    doc = json.loads(out.read_text())
    assert doc["kind"] == "latency_calibration" and doc["format_version"] == 1
    assert doc["latency_s"] == pytest.approx(doc["delay_s"] - 0.5 / RATE_HZ) and doc["latency_s"] > 0.005
    assert doc["firmware"] == {"ahrs": {"latency_s": doc["latency_s"]}}
    assert doc["logs"][0]["axis"] == "x" and len(doc["logs"][0]["steps"]) == 9
    # The same log as the CSV of `calibrate gyro` gives the same delay.
    rec = read_sim_log(logs[20.0])
    csv = tmp_path / "table.csv"
    np.savetxt(csv, np.column_stack([rec.t, rec.ref_dps, rec.raw]), delimiter=",", comments="", fmt="%.10g",
               header="t,ref_x,ref_y,ref_z,raw_x,raw_y,raw_z")
    code, text, err = quetzal(capsys, "calibrate", "latency", csv, "--json")
    assert code == 0, err
    assert json.loads(text)["delay_s"] == pytest.approx(doc["delay_s"], abs=1e-7)

    gyro = gyro_calibration(tmp_path)
    params = tmp_path / "params.json"
    code, text, err = quetzal(capsys, "params", gyro, "--latency", out, "--out", params)
    assert code == 0, err
    pdoc = json.loads(params.read_text())
    # The setting is the estimator's: the delay less half of its own period, 1 kHz by default.
    assert pdoc["firmware"]["ahrs"] == {"latency_s": pytest.approx(doc["delay_s"] - 0.5e-3, rel=1e-6)}
    assert "gyro" in pdoc["firmware"] and "EST_LATENCY" in text
    code, text, err = quetzal(capsys, "params", gyro, "--latency", out, "--out", tmp_path / "p400.json",
                              "--estimator-rate", "400")
    assert code == 0, err
    p400 = json.loads((tmp_path / "p400.json").read_text())
    assert p400["firmware"]["ahrs"]["latency_s"] == pytest.approx(doc["latency_s"], rel=1e-6)  # the log's own rate
    from quetzal.link.param_file import read_param_file
    from quetzal.sim.overrides import load_scenario_for_run

    assert read_param_file(params)["EST_LATENCY"] == pytest.approx(doc["delay_s"] - 0.5e-3, rel=1e-6)  # the SITL's
    sc = load_scenario_for_run(ROOT / "scenarios" / "paper-verification.toml", params)
    assert sc.firmware.ahrs["latency_s"] == pytest.approx(doc["delay_s"] - 0.5e-3, rel=1e-6)  # quetzal sim --params


def test_cli_bad_inputs_give_one_line_and_exit_2(logs, tmp_path, capsys):
    gyro_doc = gyro_calibration(tmp_path)
    (tmp_path / "exists.json").write_text("{}")
    cases = [
        (["calibrate", "latency", tmp_path / "absent.npz"], "cannot read it"),
        (["calibrate", "latency", logs["constant"]], "a constant-rate log cannot show a delay"),
        (["calibrate", "latency", logs[50.0], "--axis", "y"], "gyro y does not follow the table"),
        (["calibrate", "latency", logs[50.0], "--axis", "w"], "invalid choice"),
        (["calibrate", "latency", logs[50.0], "--max-delay", "1"], "the delay search must be in"),
        (["calibrate", "latency", logs[50.0], "--out", tmp_path / "exists.json"], "exists (use --force"),
        (["params", gyro_doc, "--latency", gyro_doc, "--out", tmp_path / "p.json"], "not a latency calibration"),
        (["params", gyro_doc, "--latency", tmp_path / "absent.json", "--out", tmp_path / "p.json"], "cannot read"),
    ]
    for argv, message in cases:
        code, out, err = quetzal(capsys, *argv)
        assert code == 2 and out == "", (argv, out)
        assert err.count("\n") == 1 and message in err and "Traceback" not in err, (argv, err)


def stand_run(bandwidth_hz=0.0, latency_s=0.0):
    """scenarios/stand-stabilized.toml (1 kHz, STABILIZED, 10 deg steps) with a filtered gyro."""
    data = tomllib.loads((ROOT / "scenarios" / "stand-stabilized.toml").read_text())
    data["scenario"]["log_rate_hz"] = 1000.0
    data["sensors"] = {"gyro": {"bandwidth_hz": bandwidth_hz}}
    data["firmware"]["ahrs"] = {"latency_s": latency_s}
    log = sim.run(sim.parse_scenario(data, "stand"))
    use = log.armed.astype(bool) & (log.t > 16.0)  # flying, through the roll and pitch steps
    true = Rotation.from_quat(log.q[:, [1, 2, 3, 0]]).as_euler("ZYX")[use, 1:]
    est = Rotation.from_quat(log.q_est[:, [1, 2, 3, 0]]).as_euler("ZYX")[use, 1:]
    return np.degrees(np.abs(est - true)).max()


def test_the_calibrated_latency_gives_the_closed_loop_its_estimate_back():
    # A 20 Hz gyro filter delays the rate by 8 ms: in the 1 kHz loop the estimate falls behind the
    # 10 deg steps. The delay measured on the table (7.97 ms at 400 Hz, above), less the 1 kHz
    # estimator's half period, puts it back where the unfiltered gyro has it. The truth is the
    # plant's own attitude.
    plain, filtered = stand_run(), stand_run(20.0)
    compensated = stand_run(20.0, latency_setting(7.97e-3, 1000.0))
    assert filtered > plain + 1.0
    assert compensated < plain + 0.3  # 1.34 against 1.28 deg; the filter alone: 3.25 deg
