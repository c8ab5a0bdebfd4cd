"""`quetzal sim`: the files it writes, its summary, and exit code 2 with one line for bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest

from quetzal.cli import main

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
TINY = """
[scenario]
name = "tiny"
description = "a short tether hop"
duration_s = 1.5
log_rate_hz = 50.0

[mount]
kind = "tether"

[firmware]
rate_hz = 100.0

[firmware.supervisor]
arm_checks = 6   # link and low throttle only: a 1.5 s hop cannot wait for the estimator

[[script]]
t_s = 0.2
cmd = "arm"

[[script]]
t_s = 0.4
cmd = "throttle"
value = 0.5
"""


def run_main(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


def test_sim_writes_the_log_and_the_plots(tiny, tmp_path, capsys):
    out_dir = tmp_path / "out"
    code, out, err = run_main(capsys, "sim", tiny, "--out", out_dir)
    assert code == 0 and err == ""
    for name in ("attitude.png", "rates.png", "motors.png", "esc.png", "battery.png", "position.png"):
        assert (out_dir / name).read_bytes()[:8] == PNG_MAGIC, name
    with np.load(out_dir / "log.npz") as log:
        assert log["t"].shape == (76,) and log["motor_w"].shape == (76, 4)
        assert str(log["scenario_name"]) == "tiny"
    for needle in ("tiny", "real time", "attitude error", "battery", "rpm", str(out_dir / "log.npz")):
        assert needle in out


def test_sim_json_summary(tiny, tmp_path, capsys):
    code, out, _ = run_main(capsys, "sim", tiny, "--out", tmp_path / "j", "--json", "--no-plots", "--seed", "9")
    assert code == 0
    doc = json.loads(out)
    s = doc["summary"]
    assert s["scenario"] == "tiny" and s["mount"] == "tether" and s["rows"] == 76
    assert s["duration_s"] == pytest.approx(1.5) and s["vbat_min_v"] < 12.6 and s["motor_rpm_max"] > 1000
    assert doc["files"] == [str(tmp_path / "j" / "log.npz")]


def test_sim_finds_a_shipped_scenario_by_name(tmp_path, capsys):
    code, out, _ = run_main(capsys, "sim", "paper-open-loop-stand", "--out", tmp_path, "--no-plots")
    assert code == 0 and "paper-open-loop-stand" in out and "gimbal" in out


@pytest.mark.parametrize("text, words", [
    (TINY.replace("duration_s = 1.5", "duration_s = 1.5\nspeed = 3"), "scenario.speed: unknown key"),
    (TINY.replace('kind = "tether"', 'kind = "tether"\ntether_length_m = -1'), "mount.tether_length_m"),
    (TINY.replace("value = 0.5", 'value = "half"'), "script[1].value: must be a number"),
    (TINY.replace("[mount]", "[mount"), "TOML"),
    (TINY.replace('kind = "tether"', 'kind = "tether"\ntether_stiffness_n_per_m = 1e-300\n'
                  'tether_damping_n_s_per_m = 1e309'), "tether_damping_n_s_per_m"),
])
def test_bad_scenario_exits_2_with_one_line(tmp_path, capsys, text, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code, out, err = run_main(capsys, "sim", path, "--out", tmp_path / "o")
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and str(path) in err and words in err


def test_missing_file_exits_2(tmp_path, capsys):
    code, _, err = run_main(capsys, "sim", tmp_path / "none.toml")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "cannot read" in err


def test_bad_scenario_in_a_real_process_has_no_traceback(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[airframe]\nmass_kg = 0.4\n")
    proc = subprocess.run([sys.executable, "-m", "quetzal.cli", "sim", str(path), "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip() == f"quetzal: error: {path}: scenario: missing [scenario] table (it needs at " \
                                  "least duration_s)"
