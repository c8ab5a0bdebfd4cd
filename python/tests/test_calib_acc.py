"""quetzal calibrate acc: the multi-position accelerometer fit against known sensors and the simulator."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from quetzal import sim
from quetzal.calib import acc, acc_io, params
from quetzal.cli import main as quetzal_main

G = 9.80665
TABLE_AXES = ("x", "-x", "y", "-y", "z", "-z")  # the six mountings of python/quetzal/bench/calib_protocol.py


def main(argv):
    return quetzal_main(["calibrate", "acc", *[str(a) for a in argv]])


def random_dirs(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def synthetic(k, b, n=30, seed=3, noise=0.002):
    """Window means raw = K f + b for n random orientations, with a little noise (raw units)."""
    rng = np.random.default_rng(seed)
    f = G * random_dirs(rng, n)
    return f @ np.asarray(k).T + b + noise * rng.normal(size=(n, 3)), np.full((n, 3), noise)


K_TRUE = np.diag([9.6, 9.4, 9.55])
B_TRUE = np.array([512.3, 510.8, 513.9])


def test_scale_bias_recovers_known_sensor():
    means, sems = synthetic(K_TRUE, B_TRUE)
    m, b, m_se, b_se, per, _notes, _n = acc.fit_windows(means, sems, "scale_bias", G)
    assert np.all(np.abs(b - B_TRUE) < 4 * b_se)
    want = np.diag(1.0 / np.diag(K_TRUE))
    assert np.all(np.abs(np.diag(m) - np.diag(want)) < 4 * np.diag(m_se))
    assert np.sqrt(np.mean(per ** 2)) < 0.01


def test_full_norm_only_recovers_lower_triangular_sensor():
    # A sensor whose inverse is lower-triangular: the frame Tedaldi's model fixes, so it is identifiable.
    m_true = np.array([[0.104, 0.0, 0.0], [0.0006, 0.1063, 0.0], [-0.0004, 0.0007, 0.1048]])
    means, sems = synthetic(np.linalg.inv(m_true), B_TRUE, n=40, seed=5)
    m, b, m_se, b_se, _per, _notes, _n = acc.fit_windows(means, sems, "full", G)
    assert np.all(np.abs(b - B_TRUE) < 4 * b_se)
    low = np.tril_indices(3)
    assert np.all(np.abs(m[low] - m_true[low]) < 4 * m_se[low])
    assert np.all(m[np.triu_indices(3, 1)] == 0.0)


def test_too_few_and_degenerate_orientations():
    means, sems = synthetic(K_TRUE, B_TRUE, n=5)
    with pytest.raises(acc.AccCalibrationError, match="too few orientations"):
        acc.fit_windows(means, sems, "scale_bias", G)
    means, sems = synthetic(K_TRUE, B_TRUE, n=8)
    with pytest.raises(acc.AccCalibrationError, match="too few orientations"):
        acc.fit_windows(means, sems, "full", G)
    alike = np.tile(G * np.array([0.0, 0.0, -1.0]) @ K_TRUE.T + B_TRUE, (12, 1))
    with pytest.raises(acc.AccCalibrationError, match="orientations"):
        acc.fit_windows(alike + 1e-3 * np.arange(36).reshape(12, 3), None, "scale_bias", G)


def table_scenario(axis, seed):
    return {"scenario": {"name": f"acc-{axis}", "duration_s": 10.0, "seed": seed},
            "mount": {"kind": "rate_table", "table_axis_body": axis, "profile": [{"t_s": 0.0, "rate_dps": 0.0}]},
            "airframe": {"gravity_mps2": G}, "firmware": {"rate_hz": 400.0}}


def rotation(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


@pytest.fixture(scope="module")
def table_logs(tmp_path_factory):
    """Six 10 s rest orientations of one sensor (the simulator's default accelerometer errors)."""
    out, logs = tmp_path_factory.mktemp("acc"), {}
    for axis in TABLE_AXES:
        sc = sim.parse_scenario(table_scenario(axis, 11), axis)
        logs[axis] = (sim.run(sc), out / f"{axis}.npz")
        logs[axis][0].save(logs[axis][1])
    return logs


def true_force(log):
    return rotation(log.q[len(log.q) // 2]).T @ np.array([0.0, 0.0, -G])  # body-to-NED; at rest f points up


def tilt_deg(a, b):
    return math.degrees(math.acos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))


def test_simulated_rate_table_calibration(table_logs):
    records = [acc_io.read_log(path) for _log, path in table_logs.values()]
    cal = acc.calibrate(records, "full")
    assert cal.referenced and cal.parameters == 12
    level_log = table_logs["-z"][0]
    truth = true_force(level_log)
    counts = level_log.acc_raw.astype(float)
    f = acc.apply_calibration(cal, counts).mean(axis=0)
    assert abs(np.linalg.norm(f) - G) < 0.02
    assert tilt_deg(f, truth) < 0.1
    # The firmware's nominal chain (qz_acc_default_settings) is off by the default errors.
    c, z = params.default_acc_chain().counts_to_reading()
    nominal = (c * counts - z).mean(axis=0)
    assert tilt_deg(nominal, truth) > 0.3 or abs(np.linalg.norm(nominal) - G) > 0.05
    for axis, (log, _path) in table_logs.items():
        fa = acc.apply_calibration(cal, log.acc_raw.astype(float)).mean(axis=0)
        assert abs(np.linalg.norm(fa) - G) < 0.02, axis


def test_cli_and_params(table_logs, tmp_path, capsys):
    paths = [p for _l, p in table_logs.values()]
    out = tmp_path / "acc.json"
    assert main([*paths, "--model", "full", "--out", out]) == 0
    doc = json.loads(out.read_text())
    assert doc["sensor"] == "accelerometer" and doc["raw_unit"] == "counts" and len(doc["windows"]) == 6
    assert main([*paths, "--out", out]) == 2
    assert "--force" in capsys.readouterr().err
    assert main([*paths, "--out", out, "--force"]) == 0
    # The firmware section: applying it to readings must give what the calibration gives on counts.
    gyro = {"format_version": 1, "kind": "gyro_calibration", "model": "full", "raw_unit": "deg/s",
            "matrix": (np.eye(3) * math.pi / 180).tolist(), "bias": [0.0, 0.0, 0.0]}
    pdoc = params.params_document(gyro, params.default_chain(), acc=doc)
    sec = pdoc["firmware"]["acc"]
    c, z = params.default_acc_chain().counts_to_reading()
    counts = table_logs["-z"][0].acc_raw[:50].astype(float)
    fw = (c * counts - z - np.array(sec["cal_bias"])) @ np.array(sec["cal_matrix"]).T
    want = (counts - np.array(doc["bias"])) @ np.array(doc["matrix"]).T
    assert np.allclose(fw, want, atol=1e-6)


def one_line_error(capsys, *argv):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err and "\n" not in err and "Traceback" not in err
    return err


def test_bad_input(tmp_path, capsys, table_logs):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,acc_x,acc_y\n0,1,2\n1,1,2\n")
    assert "missing column" in one_line_error(capsys, bad)
    bad.write_text("t,acc_x,acc_y,acc_z\n0,1,2,3\n1,nan,2,3\n")
    assert "not a finite number" in one_line_error(capsys, bad)
    rows = "\n".join(f"{i / 100:.2f},512,511,417" for i in range(500))
    bad.write_text("t,acc_x,acc_y,acc_z\n" + rows + "\n")
    assert "orientations" in one_line_error(capsys, bad)
    assert "orientations" in one_line_error(capsys, *[p for _l, p in list(table_logs.values())[:4]])
    assert "cannot read" in one_line_error(capsys, tmp_path / "missing.csv")
