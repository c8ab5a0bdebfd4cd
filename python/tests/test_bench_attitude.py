"""`quetzal bench attitude`: the BROAD metrics against hand-built quaternion errors (scipy), the delay
measurement and the 10 Hz resampling against analytic signals, loading, and the command on a tiny
synthetic BROAD folder. Data format: BROAD (Laidig et al., Data 6(7):72, 2021,
doi:10.3390/data6070072, CC BY 4.0); the real trials are not needed here."""

import importlib.util
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from scipy.spatial.transform import Rotation

from quetzal.bench import attitude, broad
from quetzal.cli import main

BROAD_DIR = Path(os.environ.get("QZ_BROAD_DIR") or Path(__file__).resolve().parents[3] / "shared" / "data" / "broad")
HAS_PEERS = {m: importlib.util.find_spec(m) is not None for m in ("vqf", "imufusion")}


def wxyz(rotation):
    return rotation.as_quat()[..., [3, 0, 1, 2]]


def from_wxyz(q):
    return Rotation.from_quat(np.asarray(q)[..., [1, 2, 3, 0]])


# ---- metrics -----------------------------------------------------------------------------------

def test_error_angles_recover_a_known_heading_and_inclination(rng):
    ref = Rotation.random(200, random_state=rng)
    heading = rng.uniform(-3.0, 3.0, 200)
    incl = rng.uniform(0.0, 1.5, 200)
    axis = np.stack([np.cos(h := rng.uniform(-np.pi, np.pi, 200)), np.sin(h), np.zeros(200)], axis=1)
    # Earth-side error: a rotation about the vertical after one about a horizontal axis.
    err = Rotation.from_rotvec(heading[:, None] * [0, 0, 1]) * Rotation.from_rotvec(incl[:, None] * axis)
    inc, head = broad.error_angles(wxyz(err * ref), wxyz(ref))
    np.testing.assert_allclose(inc, incl, atol=1e-7)
    np.testing.assert_allclose(head, heading, atol=1e-7)
    inc2, head2 = broad.error_angles(-wxyz(err * ref), wxyz(ref))  # q and -q are one attitude
    np.testing.assert_allclose(inc2, incl, atol=1e-7)
    np.testing.assert_allclose(head2, heading, atol=1e-7)


def test_errors_over_the_motion_phase_skip_nan_rows(rng):
    n = 400
    ref = wxyz(Rotation.random(n, random_state=rng))
    incl = np.where(np.arange(n) % 2, math.radians(1.0), math.radians(3.0))   # RMSE sqrt(5) deg
    heading = math.radians(40.0) + np.where(np.arange(n) % 2, 1, -1) * math.radians(2.0)
    err = Rotation.from_rotvec(heading[:, None] * [0, 0, 1]) * Rotation.from_rotvec(incl[:, None] * [1, 0, 0])
    est = wxyz(err * from_wxyz(ref))
    movement = np.zeros(n, bool)
    movement[100:300] = True
    est[:100] = [1, 0, 0, 0]           # outside the motion phase: must not count
    ref[150:152] = np.nan              # occluded (one row of each kind): skipped
    e = broad.errors(est, ref, movement)
    assert e.samples == 198
    assert e.inclination_rmse_deg == pytest.approx(math.sqrt(5.0), rel=1e-3)
    assert e.heading_offset_deg == pytest.approx(40.0, abs=1e-6)
    assert e.heading_rmse_deg == pytest.approx(2.0, abs=1e-6)


def test_heading_drift_is_unwrapped_across_the_wrap(rng):
    n = 1000
    ref = Rotation.random(n, random_state=rng)
    heading = np.linspace(math.radians(170.0), math.radians(170.0 + 370.0), n)  # crosses +-180 twice
    est = wxyz(Rotation.from_rotvec(heading[:, None] * [0, 0, 1]) * ref)
    e = broad.errors(est, wxyz(ref), np.ones(n, bool))
    assert e.heading_drift_deg == pytest.approx(370.0, abs=1e-6)
    assert e.inclination_rmse_deg == pytest.approx(0.0, abs=1e-5)


def test_ned_to_enu_keeps_the_sensor_and_moves_the_earth_axes(rng):
    q_ned = Rotation.random(20, random_state=rng)
    ned_to_enu = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]])  # north -> y, east -> x, down -> -z
    np.testing.assert_allclose(from_wxyz(broad.ned_to_enu(wxyz(q_ned))).as_matrix(),
                               ned_to_enu @ q_ned.as_matrix(), atol=1e-12)


# ---- delay and resampling ----------------------------------------------------------------------

AXIS = np.array([1.0, 2.0, 2.0]) / 3.0
_FREQ = (0.37, 0.91, 1.73)


def theta(t):
    return sum(0.5 / (i + 1) * np.sin(2 * np.pi * f * t + i) for i, f in enumerate(_FREQ))


def theta_dot(t):
    return sum(0.5 / (i + 1) * 2 * np.pi * f * np.cos(2 * np.pi * f * t + i) for i, f in enumerate(_FREQ))


def _fixed_axis_motion(rate_hz, seconds, delay_s=0.0):
    """Rotation about one tilted axis by theta(t): reference quaternions and a gyro delayed by delay_s."""
    t = np.arange(int(rate_hz * seconds)) / rate_hz
    return t, wxyz(Rotation.from_rotvec(theta(t)[:, None] * AXIS)), theta_dot(t - delay_s)[:, None] * AXIS


def test_reference_rate_is_the_rate_of_a_constant_rotation(rng):
    rate, w = 200.0, rng.normal(size=3)
    quat = wxyz(Rotation.from_rotvec(np.arange(50)[:, None] / rate * w))
    quat[20] = np.nan
    r = broad.reference_rate(quat, rate)
    assert np.isnan(r[[0, 19, 21, 49]]).all()
    np.testing.assert_allclose(r[np.isfinite(r)], np.linalg.norm(w), rtol=1e-9)


@pytest.mark.parametrize("delay_samples", [0.0, 0.7, 2.3])
def test_measured_delay_matches_the_delay_put_in(delay_samples):
    rate = 250.0
    _, quat, gyr = _fixed_axis_motion(rate, 40.0, delay_samples / rate)
    quat[1000:1100] = np.nan  # occlusion
    assert broad.measure_delay(gyr, quat, rate) * rate == pytest.approx(delay_samples, abs=0.1)


def test_block_means_and_hold_by_hand():
    means, last = broad.block_means(np.arange(10.0)[:, None], 4.0, 1.0)  # blocks of 4; [8, 9] incomplete
    np.testing.assert_allclose(means[:, 0], [1.5, 5.5])
    np.testing.assert_array_equal(last, [3, 7])
    means, last = broad.block_means(np.arange(7.0)[:, None], 2.5, 1.0)  # samples at 0, 0.4, ... 2.4 s
    np.testing.assert_allclose(means[:, 0], [1.0, 3.5])
    np.testing.assert_array_equal(last, [2, 4])
    held = broad.hold(np.array([[0, 1, 0, 0], [0, 0, 1, 0.0]]), last, 7, [1, 0, 0, 0])
    np.testing.assert_array_equal(held[:, 0], [1, 1, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(held[:, 2], [0, 0, 0, 0, 1, 1, 1])


def test_initial_tilt_turns_the_specific_force_up(rng):
    for r in Rotation.random(10, random_state=rng):                       # body to NED
        acc = np.tile(r.inv().apply([0.0, 0.0, -9.81]), (50, 1))
        trial = broad.Trial("t", 100.0, np.zeros((50, 3)), acc, np.zeros((50, 4)), np.ones(50, bool))
        psi, theta, phi = attitude.initial_euler(trial)
        start = Rotation.from_euler("ZYX", [psi, theta, phi])
        np.testing.assert_allclose(start.apply(acc[0]), [0, 0, -9.81], atol=1e-9)


# ---- files and the command ---------------------------------------------------------------------

def write_trial(path, rate=100.0, seconds=24.0):
    """A BROAD-format trial: 3 s still, a ramp into rotation about a tilted body axis, 3 s still at the
    end; exact gyro and accelerometer, a few occluded reference rows."""
    t = np.arange(int(rate * seconds)) / rate
    env = np.clip(np.minimum(t - 3.0, seconds - 3.0 - t), 0.0, 1.0)
    angle = env * theta(t)
    # R = mount * rot(axis, angle): its body rate is axis * d(angle)/dt. Each gyro sample is the mean
    # rate over the interval ending at it, as the estimators read it, so their integration is exact.
    ref = Rotation.from_euler("xyz", [0.3, -0.2, 1.0]) * Rotation.from_rotvec(angle[:, None] * AXIS)
    gyr = np.diff(angle, prepend=0.0)[:, None] * rate * AXIS
    acc = ref.inv().apply([0.0, 0.0, 9.81])        # specific force: up in ENU
    movement = ((t > 3.5) & (t < seconds - 3.5)).astype(np.uint8)[:, None]
    q = wxyz(ref)
    q[500:510] = np.nan
    scipy.io.savemat(path, {"imu_gyr": gyr, "imu_acc": acc, "imu_mag": np.zeros_like(acc), "opt_quat": q,
                            "opt_pos": np.zeros_like(acc), "sampling_rate": np.array([[rate]]),
                            "movement": movement, "info": "synthetic"})


def test_load_trial_reads_the_fields(tmp_path):
    write_trial(tmp_path / "01_synthetic.mat")
    trial = broad.load_trial(tmp_path / "01_synthetic.mat")
    assert (trial.name, trial.rate_hz, trial.gyr.shape, trial.quat.shape) == \
        ("01_synthetic", 100.0, (2400, 3), (2400, 4))
    assert trial.movement.dtype == bool and trial.movement.sum() == 1699


@pytest.mark.parametrize("case", ["missing", "empty", "garbage", "no_field", "bad_shape"])
def test_bad_data_exits_2_with_one_line(tmp_path, capsys, case):
    folder = tmp_path / "data"
    if case != "missing":
        folder.mkdir()
    if case == "garbage":
        (folder / "a.mat").write_bytes(b"not a MATLAB file at all")
    if case in ("no_field", "bad_shape"):
        d = {"imu_gyr": np.zeros((10, 3)), "imu_acc": np.zeros((10, 3)), "opt_quat": np.zeros((10, 4)),
             "sampling_rate": 100.0, "movement": np.ones(10)}
        d.pop("movement") if case == "no_field" else d.update(imu_acc=np.zeros((9, 3)))
        scipy.io.savemat(folder / "a.mat", d)
    assert main(["bench", "attitude", "--data", str(folder)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("quetzal: error:") and len(err.splitlines()) == 1 and "Traceback" not in err


def test_command_writes_json_and_png_on_a_synthetic_trial(tmp_path, capsys):
    (tmp_path / "data").mkdir()
    write_trial(tmp_path / "data" / "01_synthetic.mat")
    js, png = tmp_path / "a.json", tmp_path / "a.png"
    assert main(["bench", "attitude", "--data", str(tmp_path / "data"), "--json", str(js), "--plot", str(png),
                 "--repeats", "1"]) == 0
    out = capsys.readouterr().out
    assert "Inclination RMSE" in out and "Targets (issue 3)" in out
    doc = json.loads(js.read_text())
    assert png.stat().st_size > 10_000
    (trial,) = doc["trials"]
    assert set(trial["methods"]) == set(attitude.METHODS) and set(doc["mean"]) == set(attitude.METHODS)
    assert len(doc["targets"]) == 8
    # Interval-mean rates lag the instantaneous rate by half a sample, which the estimator's own
    # integration already accounts for: no latency is left to compensate.
    assert trial["delay_ms"] == pytest.approx(5.0, abs=1.0) and trial["latency_ms"] == pytest.approx(0.0, abs=1.0)
    # The motion is exact, so every frame convention must line up: a wrong one is off by degrees.
    expect_ok = {"quetzal", "quetzal_delay", "paper"} | {k for k, m in (("vqf", "vqf"), ("fusion", "imufusion"))
                                                         if HAS_PEERS[m]}
    for key in expect_ok:
        assert trial["methods"][key]["errors"]["inclination_rmse_deg"] < 0.2, key
        assert abs(trial["methods"][key]["errors"]["heading_drift_deg"]) < 0.1, key
    for key, module in (("vqf", "vqf"), ("fusion", "imufusion")):
        if not HAS_PEERS[module]:
            assert trial["methods"][key] is None and any(module in n for n in doc["notes"])


@pytest.mark.skipif(not (BROAD_DIR / "21_undisturbed_fast_combined.mat").exists(), reason="no shared BROAD data")
def test_one_real_trial_loads():
    trial = broad.load_trial(BROAD_DIR / "21_undisturbed_fast_combined.mat")
    assert trial.gyr.shape == (53612, 3) and trial.rate_hz == pytest.approx(285.714, abs=1e-3)
    assert 30_000 < trial.movement.sum() < len(trial.gyr)


def test_missing_peers_are_skipped_with_a_note(tmp_path, capsys, monkeypatch):
    (tmp_path / "data").mkdir()
    write_trial(tmp_path / "data" / "01_synthetic.mat")
    monkeypatch.setitem(__import__("sys").modules, "vqf", None)        # import vqf -> ImportError
    monkeypatch.setitem(__import__("sys").modules, "imufusion", None)
    assert main(["bench", "attitude", "--data", str(tmp_path / "data"), "--json", "-", "--repeats", "1"]) == 0
    doc = json.loads(capsys.readouterr().out)                          # stdout is the JSON alone
    assert doc["trials"][0]["methods"]["vqf"] is None and doc["trials"][0]["methods"]["fusion"] is None
    assert sum("not importable" in n for n in doc["notes"]) == 2
    cost = [t for t in doc["targets"] if t["name"].startswith("cost")]
    assert all(t["met"] is None for t in cost)


def test_an_unwritable_output_exits_2_before_the_work(tmp_path, capsys):
    (tmp_path / "data").mkdir()
    write_trial(tmp_path / "data" / "01_synthetic.mat")
    assert main(["bench", "attitude", "--data", str(tmp_path / "data"), "--plot", str(tmp_path / "no" / "a.png")]) == 2
    assert "does not exist" in capsys.readouterr().err
