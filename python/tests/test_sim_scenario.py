"""Scenario files: every shipped one loads; bad keys, types and ranges give one line naming the key."""

import copy
import math
from pathlib import Path

import pytest

from quetzal.sim import ScenarioError, load_scenario, parse_scenario
from quetzal.sim import keys as K

SCENARIOS = sorted((Path(__file__).resolve().parents[2] / "scenarios").glob("*.toml"))
BASE = {
    "scenario": {"name": "t", "duration_s": 5.0, "seed": 1},
    "mount": {"kind": "gimbal", "roll_limit_deg": 20.0},
    "firmware": {"rate_hz": 100.0, "esc": {"min_duty_pct": 5.5}},
    "script": [{"t_s": 2.0, "cmd": "throttle", "value": 0.3}, {"t_s": 1.0, "cmd": "arm"}],
}


def test_the_four_paper_and_flight_scenarios_are_shipped():
    names = {p.stem for p in SCENARIOS}
    assert {"paper-rate-table", "paper-verification", "paper-open-loop-stand", "free-flight"} <= names


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_every_shipped_scenario_loads(path):
    sc = load_scenario(path)
    assert sc.name == path.stem and sc.description
    assert sc.text == path.read_text(encoding="utf-8")
    assert [c.t_s for c in sc.script] == sorted(c.t_s for c in sc.script)
    assert all(c.t_s <= sc.duration_s for c in sc.script)


def test_paper_scenarios_use_the_papers_rates_and_profiles():
    table = load_scenario(next(p for p in SCENARIOS if p.stem == "paper-rate-table"))
    assert table.firmware.rate_hz == 10.0 and table.mount.kind == "rate_table"
    rates = [math.degrees(r) for _, r in table.mount.profile]
    assert rates == pytest.approx([5.0 * i for i in range(11)])
    stand = load_scenario(next(p for p in SCENARIOS if p.stem == "paper-open-loop-stand"))
    assert stand.mount.kind == "gimbal" and stand.firmware.esc["rate_hz"] == 50.0
    assert stand.firmware.esc["min_duty_pct"] == (5.4, 5.4, 5.5, 6.0)


def test_aliases_scalars_and_sorting():
    sc = parse_scenario(copy.deepcopy(BASE), "base")
    assert sc.mount.params["roll_limit_rad"] == pytest.approx(math.radians(20.0))
    assert sc.firmware.esc["min_duty_pct"] == (5.5,) * 4  # one number for all four motors
    assert [c.cmd for c in sc.script] == ["arm", "throttle"]
    assert sc.log_rate_hz == 100.0 and sc.seed == 1


def test_profile_in_deg_per_s_becomes_rad_per_s():
    data = {"scenario": {"duration_s": 3}, "mount": {"kind": "rate_table", "table_axis_body": "-y",
                                                       "profile": [{"t_s": 0, "rate_dps": 90.0}]}}
    sc = parse_scenario(data)
    assert sc.mount.profile == ((0.0, pytest.approx(math.pi / 2)),)
    assert sc.mount.params["table_axis_body"] == (0.0, -1.0, 0.0)


def test_timed_faults_are_parsed_with_their_names():
    data = copy.deepcopy(BASE)
    data["script"] = [{"t_s": 1, "cmd": "sensor_fault", "sensor": "acc", "axis": "z", "fault": "nan",
                       "duration_s": 0.5},
                      {"t_s": 1.5, "cmd": "motor_efficiency", "motor": 4, "value": 0.5}]
    a, b = parse_scenario(data).script
    assert (a.sensor, a.axis, a.fault, a.duration_s) == ("acc", "z", "nan", 0.5)
    assert (b.motor, b.value, b.duration_s) == (4, (0.5,), None)


def _with(path: str, value):
    """BASE with the value at a dotted path set (or deleted for value None)."""
    data = copy.deepcopy(BASE)
    *head, last = path.split(".")
    node = data
    for part in head:
        node = node[int(part)] if part.isdigit() else node.setdefault(part, {})
    if value is None:
        del node[last]
    else:
        node[last] = value
    return data


@pytest.mark.parametrize("path, value, key, words", [
    ("airframe.mas_kg", 0.4, "airframe.mas_kg", "did you mean mass_kg"),
    ("airframe.mass_kg", -1.0, "airframe.mass_kg", "> 0"),
    ("airframe.mass_kg", "heavy", "airframe.mass_kg", "must be a number"),
    ("airframe.cells", 3.5, "airframe.cells", "whole number"),
    ("airframe.motor_efficiency", [1, 1, 1], "airframe.motor_efficiency", "4 entries"),
    ("airframe.frame", "h", "airframe.frame", "'plus', 'x'"),
    ("airframe.esc_rate_hz", 400.0, "airframe.esc_rate_hz", "[firmware.esc] rate_hz"),
    ("airframe.kf_n_s2", float("nan"), "airframe.kf_n_s2", "finite"),
    ("sensors.gyro.misalignment", [[0, 0, 0], [0, 0], [0, 0, 0]], "sensors.gyro.misalignment[1]", "3 entries"),
    ("sensors.sample_rate_hz", 100.0, "sensors.sample_rate_hz", "[firmware] rate_hz"),
    ("sensors.acc.noise_density", -1.0, "sensors.acc.noise_density", ">= 0"),
    ("mount.kind", "crane", "mount.kind", "rate_table"),
    ("mount.roll_limit_rad", 0.3, "mount.roll_limit_rad", "either roll_limit_deg or roll_limit_rad"),
    ("mount.tether_length_m", 1.0, "mount.tether_length_m", "kind = 'tether'"),
    ("mount.profile", [{"t_s": 0, "rate_dps": 1}], "mount.profile", "kind = 'rate_table'"),
    ("firmware.rate_hz", 0.0, "firmware.rate_hz", "[1, 10000]"),  # IMU_RATE's range, from the parameter table
    ("firmware.supervisor.motor_test_max_s", 600.0, "firmware.supervisor.motor_test_max_s", "[0.1, 60]"),
    ("firmware.attitude.rates", "cubic", "firmware.attitude.rates", "'hold', 'linear'"),
    ("firmware.gyro.m", [0.6, 0.6, 0.6], "firmware.gyro.b", "both m and b"),
    ("scenario.duration_s", None, "scenario.duration_s", "missing"),
    ("scenario.seed", -1, "scenario.seed", "in [0, 18446744073709551615]"),
    ("scenario.log_rate_hz", 500.0, "scenario.log_rate_hz", "firmware rate_hz 100"),
    ("scenario.colour", "red", "scenario.colour", "unknown key"),
    ("script.0.cmd", "jump", "script[0].cmd", "unknown command"),
    ("script.0.value", 1.5, "script[0].value", "[0, 1]"),
    ("script.0.motor", 2, "script[0].motor", "does not apply"),
    ("script.0.t_s", 9.0, "script[0].t_s", "after the end"),
    ("script.1.t_s", None, "script[1].t_s", "missing"),
    ("weather.wind", 3.0, "weather", "unknown section"),
])
def test_bad_values_give_one_line_naming_the_key(path, value, key, words):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_with(path, value), "bad.toml")
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"bad.toml: {key}: ")
    assert words in message
    assert isinstance(info.value, ValueError) and info.value.key == key


def test_bad_profile_order_and_sensor_fault_names():
    data = {"scenario": {"duration_s": 3}, "mount": {"kind": "rate_table", "profile": [
        {"t_s": 1, "rate_dps": 1}, {"t_s": 1, "rate_dps": 2}]}}
    with pytest.raises(ScenarioError, match=r"mount\.profile\[1\]\.t_s: times must ascend"):
        parse_scenario(data)
    data = {"scenario": {"duration_s": 3}, "script": [{"t_s": 1, "cmd": "sensor_fault", "sensor": "gyro",
                                                       "axis": "w", "fault": "stuck"}]}
    with pytest.raises(ScenarioError, match=r"script\[0\]\.axis: must be one of 'x', 'y', 'z'"):
        parse_scenario(data)


def test_unreadable_and_malformed_files_name_the_file(tmp_path):
    with pytest.raises(ScenarioError, match="nope.toml: file: cannot read it"):
        load_scenario(tmp_path / "nope.toml")
    bad = tmp_path / "broken.toml"
    bad.write_text("[scenario]\nduration_s = = 3\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(bad)
    assert str(info.value).startswith(f"{bad}: TOML: ") and "\n" not in str(info.value)


def test_key_tables_match_the_c_structs():
    # The tables name C fields; a header change must show up here, not as a silent no-op.
    from quetzal.core import ffi, lib

    def names(ctype):
        return {name for name, _ in ffi.typeof(ctype).fields}

    assert set(K.AIRFRAME) == names("QsVehicleParams")
    assert set(K.MOUNT) | {"kind"} == names("QsMountParams")
    assert set(K.SENSOR) == names("QsSensorParams")
    assert set(K.IMU) | {"gyro", "acc"} == names("QsImuParams")
    assert set(K.ESC) == names("QzEscSettings")
    assert set(K.ATTITUDE) == names("QzPaperAttitudeSettings")
    assert set(K.GYRO) - {"m", "b"} == names("QzGyroSettings")
    assert set(K.FIRMWARE) - {"rate_hz"} <= names("QzVehicleSettings")
    assert set(K.CONTROL) == names("QzControlSettings")
    assert set(K.SUPERVISOR) == names("QzSupervisorSettings")
    assert [getattr(lib, f"QZ_FLIGHT_{m.upper()}") for m in K.MODES] == list(K.MODES.values())
    assert [getattr(lib, f"QS_FAULT_{f.upper()}") for f in K.FAULTS] == list(range(len(K.FAULTS)))
    assert [getattr(lib, f"QS_MOUNT_{k.upper()}") for k in K.MOUNT_KINDS] == [0, 1, 2, 3]


def test_a_scenario_without_a_rate_runs_the_firmwares_default_loop():
    # The scenario parser is pure Python, so it keeps its own copy of the C default loop rate.
    from quetzal.core import lib
    from quetzal.sim.scenario import DEFAULT_FIRMWARE_RATE_HZ

    assert DEFAULT_FIRMWARE_RATE_HZ == lib.qz_vehicle_default_settings().imu_rate_hz == 1000.0
