"""`quetzal sim` and `quetzal.sim.run` refuse, before any work, what a machine cannot finish: a run
whose memory or step count exceeds the stated limits, steps so small (or rates so low) that a run
never ends, outputs that would replace a previous run's without --force, and a scenario name that
would put the outputs outside the output directory (issue #13, findings 3 and 6)."""

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from quetzal import sim
from quetzal.cli import main

REPO = Path(__file__).resolve().parents[2]
SITL_STAND = REPO / "scenarios" / "sitl-stand.toml"
QUETZAL = [sys.executable, "-m", "quetzal.cli"]
TINY = """
[scenario]
name = "tiny"
duration_s = 0.3
log_rate_hz = 50.0

[firmware]
rate_hz = 100.0
"""


def quetzal(*argv, cwd=None, env=None, timeout=60):
    """`quetzal ARGV` in a subprocess, so a hang or a traceback cannot hide; (code, stdout, stderr)."""
    proc = subprocess.run([*QUETZAL, *map(str, argv)], capture_output=True, text=True, cwd=cwd, env=env,
                          timeout=timeout)
    return proc.returncode, proc.stdout, proc.stderr


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


def test_a_million_seconds_logged_at_1khz_is_refused_before_it_allocates(tmp_path):
    code, _, err = quetzal("sim", SITL_STAND, "--set", "scenario.duration_s=1e6", "--out", tmp_path / "x")
    line = one_line(err)
    assert code == 2 and "memory" in line and "GiB" in line and "--max-memory" in line
    assert not (tmp_path / "x" / "log.npz").exists()


def test_the_api_raises_a_scenario_error_not_memory_error():
    scenario = sim.load_scenario(SITL_STAND)
    big = dataclasses.replace(scenario, duration_s=1e6)
    with pytest.raises(sim.RunTooLarge) as caught:
        sim.run(big)
    assert isinstance(caught.value, sim.ScenarioError)
    assert "memory" in str(caught.value) and "\n" not in str(caught.value)


def test_the_memory_limit_is_an_option_and_an_environment_variable(tiny, tmp_path, monkeypatch):
    code, _, err = quetzal("sim", tiny, "--max-memory", "1e-6", "--out", tmp_path / "a", "--no-plots")
    assert code == 2 and "memory" in one_line(err)
    env = {**os.environ, "QUETZAL_SIM_MAX_MEMORY_GIB": "1e-6"}
    code, _, err = quetzal("sim", tiny, "--out", tmp_path / "b", "--no-plots", env=env)
    assert code == 2 and "QUETZAL_SIM_MAX_MEMORY_GIB" in one_line(err)
    code, _, err = quetzal("sim", tiny, "--out", tmp_path / "c", "--no-plots", "--max-memory", "1", env=env)
    assert code == 0, err  # the option has the last word
    env["QUETZAL_SIM_MAX_MEMORY_GIB"] = "lots"
    code, _, err = quetzal("sim", tiny, "--out", tmp_path / "d", "--no-plots", env=env)
    assert code == 2 and "QUETZAL_SIM_MAX_MEMORY_GIB" in one_line(err)


def test_the_step_limit_refuses_a_run_that_would_take_days(tmp_path):
    # 1e6 s with a 10 us plant step, logged once a second: little memory, 1e11 plant steps.
    code, _, err = quetzal("sim", SITL_STAND, "--set", "scenario.duration_s=1e6", "--set", "scenario.log_rate_hz=1",
                           "--set", "scenario.plant_step_s=1e-5", "--out", tmp_path / "x", "--no-plots")
    line = one_line(err)
    assert code == 2 and "steps" in line and "--max-steps" in line


def test_the_estimate_counts_rows_ticks_and_plant_steps():
    from quetzal.sim.budget import estimate

    sc = sim.parse_scenario({"scenario": {"duration_s": 2.0, "log_rate_hz": 10.0, "plant_step_s": 2.5e-4},
                             "firmware": {"rate_hz": 100.0}})
    cost = estimate(sc, esc_frame_rate_hz=50.0)
    assert cost.rows == 21 and cost.ticks == 201
    assert cost.plant_steps == 200 * 40 + 100  # forty 0.25 ms steps between ticks, plus ESC frames
    row_bytes = sum(np.dtype(f.dtype).itemsize * int(np.prod(f.columns)) for f in sim.FIELDS)
    assert cost.memory_bytes >= cost.rows * row_bytes


@pytest.mark.parametrize("key, value", [("scenario.plant_step_s", "1e-12"), ("scenario.plant_step_s", "1e-6"),
                                        ("firmware.rate_hz", "1e-300"), ("firmware.rate_hz", "0.5"),
                                        ("scenario.log_rate_hz", "1e-300")])
def test_steps_that_make_a_run_endless_are_refused(key, value, tmp_path):
    code, _, err = quetzal("sim", SITL_STAND, "--set", f"{key}={value}", "--out", tmp_path / "x", timeout=30)
    line = one_line(err)
    assert code == 2 and key in line and "must be in" in line


def test_an_existing_log_is_kept_without_force(tiny, tmp_path):
    out = tmp_path / "o"
    code, _, err = quetzal("sim", tiny, "--out", out)
    assert code == 0, err
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    code, _, err = quetzal("sim", tiny, "--out", out, "--seed", "5")
    line = one_line(err)
    assert code == 2 and "log.npz" in line and "--force" in line
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    code, _, err = quetzal("sim", tiny, "--out", out, "--seed", "5", "--force")
    assert code == 0, err
    assert (out / "log.npz").read_bytes() != before["log.npz"]
    assert sorted(p.name for p in out.iterdir()) == sorted(before)  # no temporary file left behind


def test_an_existing_plot_is_kept_without_force(tiny, tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "attitude.png").write_bytes(b"mine")
    code, _, err = quetzal("sim", tiny, "--out", out)
    assert code == 2 and "attitude.png" in one_line(err)
    assert (out / "attitude.png").read_bytes() == b"mine" and not (out / "log.npz").exists()
    # --no-plots writes no plot, so only a log.npz would be in the way.
    code, _, err = quetzal("sim", tiny, "--out", out, "--no-plots")
    assert code == 0, err
    assert (out / "attitude.png").read_bytes() == b"mine"


@pytest.mark.parametrize("name", ["../../../../elsewhere", "a/b", "..", ".hidden", "two words", "", "x" * 200,
                                  "line\nbreak"])
def test_a_name_that_is_not_a_plain_token_is_refused(name, tmp_path):
    scenario = tmp_path / "deep" / "er" / "s.toml"
    scenario.parent.mkdir(parents=True)
    scenario.write_text(TINY.replace('name = "tiny"', f"name = {json.dumps(name)}"))
    code, _, err = quetzal("sim", scenario, cwd=scenario.parent)
    line = one_line(err)
    assert code == 2 and "scenario.name" in line
    assert not (tmp_path / "elsewhere").exists() and not list(tmp_path.rglob("log.npz"))


def test_a_file_name_with_odd_characters_still_runs_under_out_sim(tmp_path):
    scenario = tmp_path / "my run.toml"
    scenario.write_text(TINY.replace('name = "tiny"\n', ""))
    code, _, err = quetzal("sim", scenario, "--no-plots", cwd=tmp_path)
    assert code == 0, err
    written = list(tmp_path.rglob("log.npz"))
    assert len(written) == 1 and written[0].parent.parent == tmp_path / "out" / "sim"


def test_main_refuses_in_process_too(tiny, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["sim", str(tiny), "--out", str(out), "--no-plots"]) == 0
    capsys.readouterr()
    assert main(["sim", str(tiny), "--out", str(out), "--no-plots"]) == 2
    assert "--force" in capsys.readouterr().err
