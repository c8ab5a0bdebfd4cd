"""quetzal.sim.run: determinism, the log's documented shapes, the .npz round trip, C-side refusals."""

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from quetzal import sim
from quetzal.sim.log import FIELDS, FLAG_NAMES, Log, true_attitude

DOCS = Path(__file__).resolve().parents[2] / "docs" / "scenarios.md"


def table_scenario(seed=5, **scenario):
    return sim.parse_scenario({
        "scenario": {"duration_s": 2.0, "seed": seed, **scenario},
        "mount": {"kind": "rate_table", "profile": [{"t_s": 0.0, "rate_dps": 0.0}, {"t_s": 0.5, "rate_dps": 20.0}]},
        "firmware": {"rate_hz": 100.0},
    }, "table")


def test_same_seed_gives_identical_arrays():
    a, b = sim.run(table_scenario()), sim.run(table_scenario())
    for f in FIELDS:
        assert_array_equal(getattr(a, f.name), getattr(b, f.name), err_msg=f.name)


def test_another_seed_changes_the_noise_not_the_physics():
    a, b = sim.run(table_scenario(seed=5)), sim.run(table_scenario(seed=6))
    assert not np.array_equal(a.acc_raw, b.acc_raw)
    assert not np.array_equal(a.gyro_raw, b.gyro_raw)
    assert_array_equal(a.table_rate, b.table_rate)  # the table does not feel the sensor noise
    assert_array_equal(a.q, b.q)


def test_log_has_the_documented_shapes_dtypes_and_times():
    log = sim.run(table_scenario(log_rate_hz=50.0))
    n = int(2.0 * 50.0) + 1
    assert len(log) == n
    for f in FIELDS:
        arr = getattr(log, f.name)
        assert arr.shape == (n, *f.columns) and arr.dtype == np.dtype(f.dtype), f.name
        assert not arr.flags.writeable
    assert np.allclose(np.diff(log.t), 1 / 50.0) and log.t[0] == 0.0
    assert np.allclose(np.linalg.norm(log.q, axis=1), 1.0) and np.allclose(np.linalg.norm(log.q_est, axis=1), 1.0)
    assert (log.scenario, log.mount) == ("table", "rate_table")


def test_docs_list_every_field_with_its_unit():
    text = DOCS.read_text(encoding="utf-8")
    for f in FIELDS:
        row = re.search(rf"^\| `{f.name}` \|([^\n]*)$", text, re.MULTILINE)
        assert row and f"| {f.unit} |" in row.group(1), f.name


def test_flag_names_follow_the_firmware_header():
    from quetzal.core import lib

    bits = [getattr(lib, f"QZ_VEHICLE_{name.upper()}") for name in FLAG_NAMES]
    assert bits == [1 << i for i in range(len(FLAG_NAMES))]


def test_npz_round_trip_keeps_arrays_units_and_the_scenario_text(tmp_path):
    path = sim.load_scenario(Path(__file__).resolve().parents[2] / "scenarios" / "paper-open-loop-stand.toml")
    log = sim.run(path)
    log.save(tmp_path / "log.npz")
    back = Log.load(tmp_path / "log.npz")
    for f in FIELDS:
        assert_array_equal(getattr(back, f.name), getattr(log, f.name), err_msg=f.name)
        assert getattr(back, f.name).dtype == np.dtype(f.dtype)
    assert (back.scenario, back.mount, back.scenario_text, back.wall_s) == (
        log.scenario, log.mount, log.scenario_text, log.wall_s)
    with np.load(tmp_path / "log.npz", allow_pickle=False) as raw:  # plain numpy, no pickles
        assert json.loads(str(raw["units"]))["motor_w"] == "rad/s"
        assert "[[script]]" in str(raw["scenario_toml"])


def test_loading_something_else_is_a_one_line_error(tmp_path):
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    for name in ("other.npz", "junk.npz", "missing.npz"):
        with pytest.raises(ValueError) as info:
            Log.load(tmp_path / name)
        assert "\n" not in str(info.value) and name in str(info.value)


@pytest.mark.parametrize("section, values, key, words", [
    ("airframe", {"inertia_kgm2": [1e-3, 1e-3, 5e-3]}, "airframe", "triangle"),
    ("airframe", {"cell_empty_v": 4.5}, "airframe", "cell_empty_v"),
    ("mount", {"kind": "gimbal", "roll_limit_deg": 95.0}, "mount", "roll_limit_rad"),
    ("firmware", {"esc": {"min_duty_pct": 8.0}}, "firmware.esc", "qz_esc_check_settings"),
    ("sensors", {"gyro": {"adc_full_scale": 2}}, "sensors", "adc_full_scale"),
])
def test_what_the_c_side_refuses_is_a_one_line_scenario_error(section, values, key, words):
    sc = sim.parse_scenario({"scenario": {"duration_s": 1.0}, section: values}, "c.toml")
    with pytest.raises(sim.ScenarioError) as info:
        sim.run(sc)
    assert str(info.value).startswith(f"c.toml: {key}: ") and words in str(info.value)
    assert "\n" not in str(info.value)


def test_a_timed_sensor_fault_rails_the_axis_then_clears():
    sc = sim.parse_scenario({
        "scenario": {"duration_s": 2.0}, "firmware": {"rate_hz": 100.0},
        "script": [{"t_s": 0.5, "cmd": "sensor_fault", "sensor": "gyro", "axis": "y", "fault": "rail_high",
                    "duration_s": 1.0}]})
    log = sim.run(sc)
    during, after = (log.t >= 0.5) & (log.t < 1.5), log.t >= 1.5
    assert np.all(log.gyro_raw[during, 1] == 1023) and np.all(log.gyro_raw[after, 1] < 1000)
    assert np.all(log.fw_flags[during] & 1) and not np.any(log.fw_flags[after] & 1)  # gyro_saturated


def test_true_attitude_on_the_rate_table_is_the_rotation_about_its_axis():
    log = sim.run(table_scenario())
    rel = true_attitude(log)
    angle = 2 * np.arctan2(np.linalg.norm(rel[:, 1:], axis=1), rel[:, 0])
    # 20 deg/s from 0.5 s, less the first-order lag (0.15 s) of the table's PI loop.
    expected = math.radians(20.0) * (1.5 - 0.15 * (1 - math.exp(-1.5 / 0.15)))
    assert angle[-1] == pytest.approx(expected, rel=1e-3)
    assert np.allclose(rel[:, 2:], 0.0, atol=1e-12)  # about body x only


def test_a_gust_force_lifts_the_vehicle_for_its_duration_only():
    mass, g, drag = 0.4, 9.80665, 0.05
    log = sim.run(sim.parse_scenario({
        "scenario": {"duration_s": 1.5}, "firmware": {"rate_hz": 100.0},
        "airframe": {"mass_kg": mass, "gravity_mps2": g, "drag_linear_n_per_mps": drag},
        "script": [{"t_s": 0.2, "cmd": "force", "value": [0.0, 0.0, -2 * mass * g], "duration_s": 0.5}]}))
    t, vz = log.t, log.vel[:, 2]
    pushed = (t > 0.3) & (t < 0.69)  # off the ground: net upward g, less drag
    accel = np.gradient(vz, t)
    assert np.allclose(accel[pushed], -g - drag / mass * vz[pushed], atol=0.02)
    after = (t > 0.72) & (log.pos[:, 2] < -0.1)
    assert np.allclose(accel[after], g - drag / mass * vz[after], atol=0.02)


def test_a_timed_motor_efficiency_returns_to_the_value_before_it():
    from quetzal.core import lib
    from quetzal.sim import structs

    sc = sim.parse_scenario({
        "scenario": {"duration_s": 5.0}, "airframe": {"motor_efficiency": [1.0, 0.9, 1.0, 1.0]},
        "script": [{"t_s": 1.0, "cmd": "motor_efficiency", "motor": 2, "value": 0.2, "duration_s": 2.0},
                   {"t_s": 3.0, "cmd": "throttle", "value": 0.1}]})
    rows = structs.commands(sc, structs.vehicle_params(sc))
    eff = [(t, index, value[0]) for t, kind, index, value, _ in rows if kind == lib.QS_CMD_MOTOR_EFFICIENCY]
    assert eff == [(1.0, 1, 0.2), (3.0, 1, pytest.approx(0.9))]
    assert [r[1] for r in rows if r[0] == 3.0] == [lib.QS_CMD_MOTOR_EFFICIENCY, lib.QS_CMD_THROTTLE]


def test_a_version_1_log_loads_with_empty_supervisor_fields(tmp_path):
    # Version 1 logs predate the supervisor's fields: they load as "nothing happened, OPEN_LOOP".
    log = sim.run(table_scenario())
    path = log.save(tmp_path / "new.npz")
    with np.load(path) as data:
        old = {k: data[k] for k in data.files if k not in ("sup_events", "failsafe", "refused_check", "flight_mode")}
    old["format_version"] = np.array(1)
    np.savez(tmp_path / "v1.npz", **old)
    back = sim.Log.load(tmp_path / "v1.npz")
    assert np.array_equal(back.q, log.q) and np.array_equal(back.fw_flags, log.fw_flags)
    assert np.all(back.sup_events == 0) and np.all(back.failsafe == -1) and np.all(back.flight_mode == 0)
    del old["t"]
    np.savez(tmp_path / "broken.npz", **old)
    with pytest.raises(ValueError, match="not a quetzal sim log"):
        sim.Log.load(tmp_path / "broken.npz")
