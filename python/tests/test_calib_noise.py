"""Allan-deviation noise characterisation against analytic results, allantools and the simulator."""

import argparse
import json
import math
import re

import numpy as np
import pytest
from scipy import stats

from quetzal.calib import noise
from quetzal.cli import main as quetzal_main
from quetzal.cli import noise as cli_noise

FS = 100.0  # Hz
KALIBR_KEYS = {"accelerometer_noise_density", "accelerometer_random_walk", "gyroscope_noise_density",
               "gyroscope_random_walk", "rostopic", "update_rate"}


def white(rng, density, n, fs=FS):
    """Discrete white noise of continuous density N (unit/sqrt(Hz)): sigma per sample N sqrt(f_s)."""
    return density * math.sqrt(fs) * rng.standard_normal(n)


def walk(rng, k, n, fs=FS):
    """A random walk of density K (unit/sqrt(s)): steps of K sqrt(tau0)."""
    return np.cumsum(k / math.sqrt(fs) * rng.standard_normal(n))


def walk_adev(k, m, fs=FS):
    """Exact Allan deviation of the point-sampled walk: K^2 tau0 (2 m^2 + 1) / (6 m) -> K^2 tau / 3."""
    return k * np.sqrt((2.0 * m ** 2 + 1.0) / (6.0 * m) / fs)


def test_white_noise_follows_sigma_over_root_tau_and_gives_back_its_density(rng):
    density = 0.01
    axis = noise.analyse_axis(white(rng, density, 20_000), FS, confidence=0.997)
    a = axis.allan
    expected = density / np.sqrt(a.tau)
    assert np.all((a.low <= expected) & (expected <= a.high))  # every point, at three sigma
    assert axis.white.kind == "fit" and axis.white.low <= density <= axis.white.high
    assert abs(axis.white.value / density - 1.0) < 0.02
    assert axis.white.tau_min == pytest.approx(1.0 / FS) and axis.white.points >= 20
    assert axis.random_walk.kind == "upper bound"


def test_random_walk_has_a_half_slope_and_gives_back_its_density(rng):
    k = 1e-3
    y = walk(rng, k, 20_000)
    a = noise.analyse_axis(y, FS, confidence=0.997, max_fraction=0.25).allan
    expected = walk_adev(k, a.m)
    assert np.all((a.low <= expected) & (expected <= a.high))  # every point, at three sigma
    assert np.all(np.abs(a.slope[(a.m >= 10) & (a.m <= 300)] - 0.5) < 0.15)
    axis = noise.analyse_axis(y, FS, confidence=0.95, max_fraction=0.25)
    rw = axis.random_walk
    assert rw.kind == "fit" and rw.low <= k <= rw.high and rw.tau_min >= 10 / FS
    assert axis.white.kind == "upper bound"


def test_white_noise_plus_random_walk_gives_back_both(rng):
    n_density, k = 0.01, 0.01  # the two lines cross at tau = sqrt(3) N / K = 1.7 s
    y = white(rng, n_density, 50_000, fs=50.0) + walk(rng, k, 50_000, fs=50.0)
    axis = noise.analyse_axis(y, 50.0, confidence=0.95, max_fraction=0.25)
    w, rw = axis.white, axis.random_walk
    assert w.kind == "fit" and w.low <= n_density <= w.high
    assert rw.kind == "fit" and rw.low <= k <= rw.high
    assert w.tau_max < math.sqrt(3) * n_density / k < rw.tau_min  # each line on its own side of the crossing
    assert axis.bias.tau == pytest.approx(math.sqrt(3) * n_density / k, rel=0.5)  # the minimum is at the crossing


def test_flicker_floor_is_0664_b():
    # IEEE Std 952 writes the flicker rate PSD two-sided, B^2 / (2 pi f): one-sided B^2 / (pi f).
    b, n = 1e-3, 2 ** 16
    rng = np.random.default_rng(5)
    f = np.fft.rfftfreq(n, 1.0 / FS)
    psd = np.zeros_like(f)
    psd[1:] = b ** 2 / (math.pi * f[1:])
    spectrum = (rng.standard_normal(len(f)) + 1j * rng.standard_normal(len(f))) * np.sqrt(psd * FS * n / 4)
    axis = noise.analyse_axis(np.fft.irfft(spectrum, n), FS, max_fraction=0.02, confidence=0.95)
    a = axis.allan
    floor = (a.tau >= 0.1) & (a.tau <= 5.0)  # flat, and well determined
    assert np.median(a.adev[floor]) == pytest.approx(noise.FLICKER_FACTOR * b, rel=0.02)
    assert np.all(np.abs(a.slope[a.m >= 4]) < 0.1)
    # The minimum of a noisy floor sits low (here by 12 %), but within its interval.
    assert axis.bias.low <= noise.FLICKER_FACTOR * b <= axis.bias.high
    assert axis.bias.value == pytest.approx(axis.bias.minimum / 0.664, rel=1e-3)


@pytest.mark.parametrize("kind, m", [("white", [1, 10, 100]), ("walk", [10, 50])])
def test_confidence_intervals_cover_the_truth_about_as_often_as_they_say(kind, m):
    # Monte Carlo check of the EDF formulas: the 68 % interval holds the true deviation ~68 % of the time.
    rng = np.random.default_rng(11)
    m = np.array(m)
    alpha = 0 if kind == "white" else -2
    edf = noise.edf_oadev(2001, m, alpha)
    lo = np.sqrt(edf / stats.chi2.ppf(0.5 + noise.ONE_SIGMA / 2, edf))
    hi = np.sqrt(edf / stats.chi2.ppf(0.5 - noise.ONE_SIGMA / 2, edf))
    truth = 0.01 / np.sqrt(m / FS) if kind == "white" else walk_adev(1e-3, m)
    hits = np.zeros(len(m))
    trials = 300
    for _ in range(trials):
        y = white(rng, 0.01, 2000) if kind == "white" else walk(rng, 1e-3, 2000)
        a = noise.overlapping_adev(y, FS, m)
        hits += (a * lo <= truth) & (truth <= a * hi)
    assert np.all(np.abs(hits / trials - noise.ONE_SIGMA) < 0.09), hits / trials


def test_overlapping_adev_and_edf_match_allantools(rng):
    allantools = pytest.importorskip("allantools")
    y = 0.3 + white(rng, 0.02, 30_000) + walk(rng, 2e-3, 30_000)  # an offset too: it must cancel
    m = noise.cluster_sizes(len(y), max_fraction=0.45)
    taus, adev, _, _ = allantools.oadev(y, rate=FS, data_type="freq", taus=m / FS)
    assert np.allclose(taus, m / FS)
    assert np.allclose(noise.overlapping_adev(y, FS, m), adev, rtol=1e-9, atol=0)
    for alpha in (2, 0, -1, -2):
        ours = noise.edf_oadev(len(y) + 1, m, alpha)
        theirs = [allantools.edf_simple(len(y) + 1, int(k), alpha) for k in m]
        assert np.allclose(ours, theirs, rtol=1e-12)


def test_units_are_spelled_out_and_converted():
    axis = noise.analyse_axis(white(np.random.default_rng(1), math.radians(0.1), 5000), FS, "gyro_x", "gyro")
    units = noise.in_units(axis)
    w = units["white_noise"]
    assert w["value_deg/sqrt(h)"] == pytest.approx(math.degrees(w["value_rad/s/sqrt(Hz)"]) * 60.0)
    b = units["bias_instability"]
    assert b["over_0.664_deg/h"] == pytest.approx(math.degrees(b["curve_minimum_rad/s"]) * 3600 / 0.664, rel=1e-3)
    acc = noise.in_units(noise.analyse_axis(white(np.random.default_rng(2), 1e-3, 5000), FS, "acc_x", "acc"))
    assert acc["bias_instability"]["curve_minimum_mg"] == pytest.approx(
        acc["bias_instability"]["curve_minimum_m/s^2"] / 9.80665e-3)
    assert acc["white_noise"]["term"] == "velocity random walk" and "value_m/s/sqrt(h)" in acc["white_noise"]


def _six_axes(rng, n=20_000):
    gyro = [white(rng, 0.002 * (1 + i), n) + walk(rng, 1e-4, n) for i in range(3)]
    acc = [white(rng, 0.02, n) + 9.81 * (i == 2) for i in range(3)]
    return gyro, acc


def _kalibr_values(text):
    values = {}
    for line in text.splitlines():
        found = re.match(r"^(\w+):\s*(\S+)", line)
        if found:
            values[found[1]] = found[2]
    return values


def test_kalibr_yaml_has_kalibrs_keys_and_the_largest_axis(rng):
    gyro, acc = _six_axes(rng)
    axes = ([noise.analyse_axis(g, FS, f"gyro_{a}", "gyro") for g, a in zip(gyro, "xyz")]
            + [noise.analyse_axis(c, FS, f"acc_{a}", "acc") for c, a in zip(acc, "xyz")])
    text = noise.kalibr_yaml(axes, FS, "/quetzal/imu")
    values = _kalibr_values(text)
    assert set(values) == KALIBR_KEYS
    assert float(values["gyroscope_noise_density"]) == pytest.approx(max(a.white.value for a in axes[:3]), rel=1e-6)
    assert float(values["gyroscope_noise_density"]) == pytest.approx(0.006, rel=0.05)  # the z axis
    assert float(values["update_rate"]) == FS and values["rostopic"] == "/quetzal/imu"
    assert re.search(r"gyroscope_random_walk: \S+ +# rad/s\^2/sqrt\(Hz\)", text)
    assert re.search(r"accelerometer_noise_density: \S+ +# m/s\^2/sqrt\(Hz\)", text)
    yaml = pytest.importorskip("yaml")
    assert set(yaml.safe_load(text)) == KALIBR_KEYS
    with pytest.raises(noise.NoiseInputError, match="all three"):
        noise.kalibr_yaml(axes[:3], FS)


def _write_csv(path, rng, header=None, n=6000, gyro_scale=1.0):
    gyro, acc = _six_axes(rng, n)
    t = np.arange(n) / FS
    header = header or "t,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,acc_x_mps2,acc_y_mps2,acc_z_mps2"
    data = np.column_stack([t, *(g * gyro_scale for g in gyro), *acc])
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.12g")
    return path


def test_command_reads_a_csv_and_writes_yaml_and_plot(tmp_path, capsys):
    log = _write_csv(tmp_path / "imu.csv", np.random.default_rng(3))
    out_yaml, out_png = tmp_path / "imu.yaml", tmp_path / "adev.png"
    assert quetzal_main(["noise", str(log), "--yaml", str(out_yaml), "--plot", str(out_png), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["sample_rate_hz"] == pytest.approx(FS)
    assert [a["name"] for a in doc["axes"]] == ["gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z"]
    gz = doc["axes"][2]["white_noise"]
    assert gz["value_rad/s/sqrt(Hz)"] == pytest.approx(0.006, rel=0.05) and gz["kind"] == "fit"
    assert set(_kalibr_values(out_yaml.read_text())) == KALIBR_KEYS
    assert out_png.read_bytes()[:4] == b"\x89PNG"
    # The same samples in deg/s, read through the names' unit suffix, give the same numbers.
    deg = _write_csv(tmp_path / "deg.csv", np.random.default_rng(3), gyro_scale=180.0 / math.pi,
                     header="t,gyro_x_dps,gyro_y_dps,gyro_z_dps,acc_x_mps2,acc_y_mps2,acc_z_mps2")
    assert quetzal_main(["noise", str(deg), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)["axes"][2]["white_noise"]["value_rad/s/sqrt(Hz)"]
    assert again == pytest.approx(gz["value_rad/s/sqrt(Hz)"], rel=1e-6)


def test_existing_outputs_are_kept_without_force(tmp_path, rng, capsys):
    log = _write_csv(tmp_path / "imu.csv", rng)
    out = tmp_path / "imu.yaml"
    out.write_text("mine\n")
    assert quetzal_main(["noise", str(log), "--yaml", str(out)]) == 2
    assert "--force" in capsys.readouterr().err and out.read_text() == "mine\n"
    assert quetzal_main(["noise", str(log), "--yaml", str(out), "--force"]) == 0
    assert set(_kalibr_values(out.read_text())) == KALIBR_KEYS


def _bad(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


GOOD_ROWS = "".join(f"{k / FS},{math.sin(k * 1.3)},{math.cos(k * 0.7)},{math.sin(k * 2.9)}\n" for k in range(300))


@pytest.mark.parametrize("name, text, args, message", [
    ("cols.csv", "t,a,b\n" + "0,1,2\n" * 200, [], "no gyro or accelerometer columns"),
    ("nan.csv", "t,gyro_x_dps\n" + "".join(f"{k / FS},{'nan' if k == 50 else k % 7}\n" for k in range(300)), [],
     "row 52, column gyro_x_dps: not a finite number"),
    ("text.csv", "t,gyro_x_dps\n" + "".join(f"{k / FS},{'x' if k == 9 else k % 7}\n" for k in range(300)), [],
     "row 11, column gyro_x_dps: 'x' is not a number"),
    ("back.csv", "t,gyro_x_dps\n" + "".join(f"{(k if k != 100 else 5) / FS},{k % 7}\n" for k in range(300)), [],
     "time does not increase at row 102"),
    ("gap.csv", "t,gyro_x_dps\n" + "".join(f"{(k + (k > 100)) / FS},{k % 7}\n" for k in range(300)), [],
     "not uniformly sampled"),
    ("mixed.csv", "t,gyro_x_dps,gyro_y_rad_s,gyro_z_dps\n" + GOOD_ROWS, [], "mixed units"),
    ("unit.csv", "t,gyro_x_dps,gyro_y_dps,gyro_z_dps\n" + GOOD_ROWS, ["--unit", "rad/s"], "mixed units"),
    ("bare.csv", "t,gx,gy,gz\n" + GOOD_ROWS, ["--columns", "gx,gy,gz"], "give --unit"),
    ("short.csv", "t,gyro_x_dps\n" + "".join(f"{k / FS},{k % 7}\n" for k in range(50)), [], "too few"),
    ("ragged.csv", "t,gyro_x_dps\n0,1\n0.01\n", [], "row 3 has 1 fields"),
    ("notime.csv", "gyro_x_dps\n" + "1\n" * 200, [], "no time column"),
    ("flat.csv", "t,gyro_x_dps\n" + "".join(f"{k / FS},1\n" for k in range(300)), [], "no axis changes"),
    ("gyro.csv", "t,gyro_x_dps,gyro_y_dps,gyro_z_dps\n" + GOOD_ROWS, ["--yaml", "{tmp}/o.yaml"], "all three"),
    ("missing.csv", None, [], "no such file"),
    ("plot.csv", "t,gyro_x_dps\n", ["--plot", "{tmp}/a.foo"], "cannot write a plot as '.foo'"),
    ("folder.csv", "t,gyro_x_dps\n", ["--yaml", "{tmp}/no/such/o.yaml"], "its folder does not exist"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, name, text, args, message):
    path = _bad(tmp_path, name, text) if text is not None else tmp_path / name
    code = quetzal_main(["noise", str(path), *[a.format(tmp=tmp_path) for a in args]])
    err = capsys.readouterr().err
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_register_adds_the_noise_command_to_any_parser(tmp_path, rng):
    parser = argparse.ArgumentParser()
    register_into = parser.add_subparsers()
    cli_noise.register(register_into)
    log = _write_csv(tmp_path / "imu.csv", rng)
    args = parser.parse_args(["noise", str(log), "--rate", "100", "--json"])
    assert args.func is args.run and args.rate == 100.0
    assert args.func(args) == 0


@pytest.fixture(scope="module")
def still_log():
    from quetzal import sim

    # A still IMU on the ground: the free mount, disarmed, 60 s at 200 Hz. Gyro noise 0.2 deg/s/sqrt(Hz)
    # is 2.8 deg/s per sample, 1.75 counts of the 10-bit ADC (1.61 deg/s per count), so the
    # rounding error is nearly uniform and independent of the signal (Widrow) and adds
    # LSB^2 / 12 per sample in quadrature. The default 0.05 would be 0.44 counts: the ADC would
    # then add some 20 % and that model no longer holds well.
    return sim.run(sim.parse_scenario({
        "scenario": {"duration_s": 60.0, "seed": 17},
        "sensors": {"gyro": {"noise_density": 0.2}, "acc": {"noise_density": 0.03}},
        "mount": {"kind": "free"}, "firmware": {"rate_hz": 200.0}}, "still"))


def expected_density(density, lsb, fs=200.0):
    return math.sqrt(density ** 2 + lsb ** 2 / (12.0 * fs))


def test_simulated_still_gyro_gives_back_its_noise_density(still_log):
    lsb_dps = 3.3 / 1023 / 0.002  # the gyro chain: counts -> V -> deg/s
    target = math.radians(expected_density(0.2, lsb_dps))  # rad/s/sqrt(Hz); the firmware's scale is identity
    for i, name in enumerate("xyz"):
        axis = noise.analyse_axis(still_log.gyro_rate[:, i], 200.0, f"gyro_{name}", "gyro", confidence=0.99)
        assert axis.white.kind == "fit" and axis.white.low <= target <= axis.white.high, name
        assert axis.lsb == pytest.approx(math.radians(lsb_dps), rel=1e-5)


def test_command_reads_a_simulator_log(still_log, tmp_path, capsys):
    path = still_log.save(tmp_path / "log.npz")
    argv = ["noise", str(path), "--json", "--confidence", "0.99", "--yaml", str(tmp_path / "imu.yaml")]
    assert quetzal_main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["sample_rate_hz"] == pytest.approx(200.0) and doc["samples"] == 12001
    acc_lsb = 3.3 / 1023 / 0.0306  # m/s^2 per count through the firmware's accelerometer chain
    for axis in doc["axes"]:
        w = axis["white_noise"]
        unit = "rad/s/sqrt(Hz)" if axis["sensor"] == "gyro" else "m/s^2/sqrt(Hz)"
        target = (math.radians(expected_density(0.2, 3.3 / 1023 / 0.002)) if axis["sensor"] == "gyro"
                  else expected_density(0.03, acc_lsb))
        low, high = w[f"interval_{unit}"]
        assert low <= target <= high, axis["name"]
    assert set(_kalibr_values((tmp_path / "imu.yaml").read_text())) == KALIBR_KEYS


def test_figure_has_one_panel_per_sensor(rng):
    from matplotlib.figure import Figure

    gyro, acc = _six_axes(rng, 4000)
    axes = [noise.analyse_axis(gyro[0], FS, "gyro_x", "gyro"), noise.analyse_axis(acc[0], FS, "acc_x", "acc")]
    fig = noise.figure(axes, "test")
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    assert fig.axes[0].get_xscale() == "log" and fig.axes[0].get_yscale() == "log"
