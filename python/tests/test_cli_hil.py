"""`quetzal hil`: bad input is one line on stderr with exit code 2 before QEMU starts, and a short
stand flight on the emulated board writes its files and flies what the host lockstep flies.

The real run is skipped without qemu-system-arm or the image (QZ_ARM_BUILD, default build/arm),
unless QZ_REQUIRE_ARM=1 (make test), which makes that a failure, as in test_qemu_hil.py.
"""

from __future__ import annotations

import dataclasses
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from quetzal.cli import main
from quetzal.sim.overrides import load_scenario_for_run
from quetzal.sim.runner import run

ROOT = Path(__file__).resolve().parents[2]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
T_ARM, T_STEP, T_END, RATE_HZ = 1.5, 2.2, 3.0, 1000.0

# stand-stabilized.toml cut to T_END: the quick-start estimator (arming checks pass about a second
# after boot) and a script of MANUAL_CONTROL's exact thousandths, so that the link gives the board
# the numbers the script gives the host run.
SHORT_STAND = ["stand-stabilized", "--set", f"scenario.duration_s={T_END}",
               "--set", "firmware.ahrs={tau_acc_s = 0.25, rest_time_s = 0.3, rest_filter_tau_s = 0.1}",
               "--set", 'script=[{t_s = 0.5, cmd = "mode", mode = "stabilized"}, '
                        f'{{t_s = {T_ARM}, cmd = "arm"}}, {{t_s = 1.8, cmd = "throttle", value = 0.4}}, '
                        f'{{t_s = {T_STEP}, cmd = "sticks", value = [0.333, 0.0, 0.0]}}]']


def roll_pitch_deg(q: np.ndarray) -> np.ndarray:
    w, x, y, z = np.asarray(q).T
    return np.degrees(np.stack([np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
                                np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))], axis=1))


def run_main(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(capsys, *argv) -> str:
    code, out, err = run_main(capsys, *argv)
    assert code == 2 and out == "", (code, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("quetzal hil: error: "), err
    return lines[0]


def test_a_missing_image_names_it_and_the_make_target(tmp_path, capsys):
    missing = tmp_path / "nothing.elf"
    line = one_line_error(capsys, "hil", "stand-stabilized", "--image", str(missing), "--out", str(tmp_path / "o"))
    if shutil.which("qemu-system-arm") is not None:
        assert str(missing) in line
    assert line.endswith("(run make arm-build)")
    assert not (tmp_path / "o").exists()  # nothing is written before the inputs are checked


def test_the_default_image_follows_qz_arm_build(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("QZ_ARM_BUILD", str(tmp_path / "no-build"))
    line = one_line_error(capsys, "hil", "stand-stabilized", "--out", str(tmp_path / "o"))
    assert "make arm-build" in line
    if shutil.which("qemu-system-arm") is not None:
        assert str(tmp_path / "no-build" / "qz_flight_qemu.elf") in line


def test_a_missing_qemu_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))  # an empty folder: no qemu-system-arm on it
    line = one_line_error(capsys, "hil", "stand-stabilized", "--out", str(tmp_path / "o"))
    assert "qemu-system-arm" in line and "make deps" in line and line.endswith("run make arm-build)")


def test_a_bad_scenario_is_one_line(tmp_path, capsys):
    line = one_line_error(capsys, "hil", str(tmp_path / "missing.toml"))
    assert "missing.toml" in line
    broken = tmp_path / "broken.toml"
    broken.write_text("[scenario]\nduration_s = -1.0\n")
    line = one_line_error(capsys, "hil", str(broken))
    assert "duration_s" in line


@pytest.mark.parametrize("assignment, needle", [
    ("scenario.duration_s", "KEY=VALUE"),           # no '='
    ("bogus.key=1", "bogus"),                       # an unknown section
    ("scenario.duration_s=[1, 2", "duration_s"),    # neither TOML nor one word
    ("scenario.duration_s=2.0", "script"),          # the script would run past the end
])
def test_a_bad_set_is_one_line(capsys, assignment, needle):
    line = one_line_error(capsys, "hil", "stand-stabilized", "--set", assignment)
    assert needle in line


def test_an_existing_out_needs_force(flight_image, tmp_path, capsys):
    (tmp_path / "hil.npz").write_bytes(b"earlier run")
    line = one_line_error(capsys, "hil", *SHORT_STAND, "--image", str(flight_image), "--out", str(tmp_path))
    assert "--force" in line and (tmp_path / "hil.npz").read_bytes() == b"earlier run"


def test_a_short_stand_flight_matches_the_host_lockstep(flight_image, tmp_path, capsys):
    out_dir = tmp_path / "hil"
    code, out, err = run_main(capsys, "hil", *SHORT_STAND, "--image", str(flight_image), "--out", str(out_dir))
    assert code == 0, err
    assert (out_dir / "attitude.png").read_bytes()[:8] == PNG_MAGIC
    with np.load(out_dir / "hil.npz") as log:
        t, q, armed = log["t"], log["q"], log["armed"]
        assert int(log["dropped"]) == 0 and int(log["resent"]) == 0
    # One row per firmware tick, every tick of the run, in firmware time.
    assert len(t) == int(T_END * RATE_HZ) + 1 and np.allclose(np.diff(t), 1.0 / RATE_HZ)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)
    assert armed.any() and T_ARM <= t[np.argmax(armed)] < T_ARM + 0.05
    # The stick asked for a third of STABILIZED's 30 deg of roll.
    assert abs(roll_pitch_deg(q[t >= T_END - 0.3])[:, 0].mean() - 10.0) < 1.5
    match = re.search(r"largest roll/pitch difference (\S+) deg", out)
    assert match, out
    assert float(match.group(1)) < 0.1
    # The same difference, recomputed here from the stored attitude and a host run of our own.
    host = run(dataclasses.replace(load_scenario_for_run(ROOT / "scenarios" / "stand-stabilized.toml",
                                                         None, tuple(SHORT_STAND[2::2])), log_rate_hz=RATE_HZ))
    assert np.allclose(np.asarray(host.t), t)
    ours = np.abs(roll_pitch_deg(np.asarray(host.q)) - roll_pitch_deg(q)).max()
    assert abs(float(match.group(1)) - ours) <= 1e-3 * (1.0 + ours)
    ticks = re.search(r"ticks\s+(\d+) at 1000 Hz", out)
    assert ticks and int(ticks.group(1)) == len(t)
    assert f"wrote {out_dir / 'hil.npz'}, {out_dir / 'attitude.png'}" in out

    # A second run into the same folder overwrites with --force.
    code, _, err = run_main(capsys, "hil", *SHORT_STAND, "--image", str(flight_image), "--out", str(out_dir),
                            "--force", "--no-plots")
    assert code == 0, err
