"""`quetzal sim --set KEY=VALUE`: the assignment syntax, where values land, and one-line errors."""

import json
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from quetzal.cli import main
from quetzal.sim import ScenarioError
from quetzal.sim.log import Log
from quetzal.sim.overrides import apply_assignments, load_scenario_for_run, parse_assignment

TABLE = """
[scenario]
name = "table"
duration_s = 4.0

[mount]
kind = "rate_table"
table_axis_body = "x"
profile = [{ t_s = 0.0, rate_dps = 0.0 }, { t_s = 1.0, rate_dps = 20.0 }]

[firmware]
rate_hz = 100.0

[[script]]
t_s = 1.0
cmd = "arm"
"""


@pytest.fixture
def table(tmp_path):
    path = tmp_path / "table.toml"
    path.write_text(TABLE)
    return path


@pytest.mark.parametrize("text, path, value", [
    ("mount.table_axis_body=y", ("mount", "table_axis_body"), "y"),
    ("mount.table_axis_body=-z", ("mount", "table_axis_body"), "-z"),
    ('mount.table_axis_body="y"', ("mount", "table_axis_body"), "y"),
    ("scenario.duration_s=10", ("scenario", "duration_s"), 10),
    ("scenario.duration_s = 2.5e1", ("scenario", "duration_s"), 25.0),
    ("firmware.gyro.m=[0.64, 0.63, 0.627]", ("firmware", "gyro", "m"), [0.64, 0.63, 0.627]),
    ("mount.profile=[{t_s = 0.0, rate_dps = 5.0}]", ("mount", "profile"), [{"t_s": 0.0, "rate_dps": 5.0}]),
    ("script[0].t_s=2", ("script", 0, "t_s"), 2),
    ("mount.profile[1].rate_dps=inf", ("mount", "profile", 1, "rate_dps"), float("inf")),
    ("sensors.gyro.enabled=true", ("sensors", "gyro", "enabled"), True),
])
def test_assignments_parse_as_dotted_paths_and_toml_values(text, path, value):
    assert parse_assignment(text) == (path, value)


def test_assignments_replace_index_and_create_tables_without_touching_the_input():
    data = tomllib.loads(TABLE)
    sets = [parse_assignment(s) for s in ("mount.table_axis_body=y", "mount.profile[1].rate_dps=30",
                                           "sensors.gyro.noise_density=0", "script=[]")]
    out = apply_assignments(data, sets)
    assert out["mount"]["table_axis_body"] == "y" and out["mount"]["profile"][1]["rate_dps"] == 30
    assert out["sensors"] == {"gyro": {"noise_density": 0}} and out["script"] == []
    assert data == tomllib.loads(TABLE)  # a deep copy: the caller's dict is unchanged


def test_a_later_assignment_wins():
    sets = [parse_assignment(s) for s in ("scenario.seed=1", "scenario.seed=2")]
    assert apply_assignments(tomllib.loads(TABLE), sets)["scenario"]["seed"] == 2


@pytest.mark.parametrize("text, words", [
    ("mount.table_axis_body", "must be KEY=VALUE"),
    ("=3", "must be KEY=VALUE"),
    ("mount..kind=x", "is not a key name"),
    ("mount.profile[x]=1", "is not a key name"),
    ("mount.profile=[1, 2", "neither a TOML value nor one bare word"),
    ("scenario.name=two words", "neither a TOML value nor one bare word"),
    ("mount.kind.speed=1", "not a table"),
    ("mount.profile[5].t_s=1", "index out of range (mount.profile has 2 entries)"),
    ("mount[0]=1", "not an array"),
    ("airframe[0].mass_kg=1", "no such array to index"),
])
def test_malformed_assignments_are_one_line_errors(text, words):
    with pytest.raises(ScenarioError) as err:
        apply_assignments(tomllib.loads(TABLE), [parse_assignment(text)])
    assert words in str(err.value) and "\n" not in str(err.value) and str(err.value).startswith("--set: ")


def test_the_override_changes_the_run_and_the_log_says_so(table, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["sim", str(table), "--set", "mount.table_axis_body=y", "--set", "scenario.duration_s=3",
                 "--out", str(out), "--no-plots"]) == 0
    log = Log.load(out / "log.npz")
    assert log.t[-1] == pytest.approx(3.0) and len(log.t) == 301  # 100 Hz, both ends
    # The table turns the body about its y axis now: the true rate is about y, none about x or z.
    late = log.t > 2.5
    assert np.degrees(np.asarray(log.omega)[late, 1]) == pytest.approx(20.0, abs=0.5)
    assert np.abs(np.degrees(np.asarray(log.omega)[late][:, [0, 2]])).max() < 0.01
    stored = json.loads(log.scenario_text)
    assert stored["mount"]["table_axis_body"] == "y" and stored["scenario"]["name"] == "table"
    assert "wrote" in capsys.readouterr().out


def test_set_comes_after_params(table, tmp_path):
    params = tmp_path / "p.json"
    params.write_text(json.dumps({"format_version": 1, "kind": "firmware_params",
                                  "firmware": {"esc": {"min_duty_pct": [5.4, 5.4, 5.5, 6.0], "rate_hz": 50.0}}}))
    sc = load_scenario_for_run(table, params, ("firmware.esc.min_duty_pct=5.0",))
    assert sc.firmware.esc["min_duty_pct"] == (5.0, 5.0, 5.0, 5.0) and sc.firmware.esc["rate_hz"] == 50.0
    assert str(params) in sc.source and "--set" in sc.source


def test_without_overrides_the_file_text_is_kept(table):
    assert load_scenario_for_run(table).text == TABLE


@pytest.mark.parametrize("assignment, words", [
    ("mount.tabel_axis_body=y", "mount.tabel_axis_body: unknown key (did you mean table_axis_body?)"),
    ("mount.table_axis_body=w", "mount.table_axis_body: must be one of"),
    ("scenario.duration_s=-1", "scenario.duration_s: must be in"),
    ("mount.profile[1].rate_dps=fast", "mount.profile[1].rate_dps: must be a number"),
    ("script[0].t_s=9", "script[0].t_s: 9 s is after the end of the run"),
    ("firmware.nope.x=1", "firmware.nope: unknown key"),
])
def test_bad_keys_and_values_exit_2_with_one_line_from_the_scenario_parser(table, tmp_path, capsys, assignment,
                                                                             words):
    code = main(["sim", str(table), "--set", assignment, "--out", str(tmp_path / "o")])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert f"{table} + --set: {words}" in err
    assert not (tmp_path / "o").exists()


def test_a_bad_assignment_in_a_real_process_has_no_traceback(table, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "quetzal.cli", "sim", str(table), "--set", "mount.profile=[1,",
                           "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert proc.stderr.startswith("quetzal: error: --set: mount.profile: '[1,' is neither a TOML value")
