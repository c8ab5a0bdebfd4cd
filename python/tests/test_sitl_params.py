"""The SITL's parameter store: atomic writes, and a value set over MAVLink surviving a restart."""

import json
import os

import pytest

from quetzal.sitl.params_file import ParamFile


class Values(list):
    """Stands in for the C float array the firmware hands the store."""


def table_values(pf):
    return Values(e.default for e in pf.table)


def test_save_then_load_round_trips_by_name(tmp_path):
    pf = ParamFile(tmp_path / "p.json")
    values = table_values(pf)
    e = next(e for e in pf.table if not e.is_int and e.max > e.min)
    values[e.index] = (e.min + e.max) / 2
    assert pf.save_from(values, len(values)) == 0
    fresh = ParamFile(tmp_path / "p.json")
    loaded = Values([0.0] * len(values))
    assert fresh.load_into(loaded, len(loaded)) == len(loaded)
    assert loaded[e.index] == pytest.approx((e.min + e.max) / 2)
    assert json.loads((tmp_path / "p.json").read_text())["params"][e.name] == pytest.approx(values[e.index])


def test_a_crash_mid_write_keeps_the_old_set(tmp_path, monkeypatch):
    path = tmp_path / "p.json"
    pf = ParamFile(path)
    values = table_values(pf)
    assert pf.save_from(values, len(values)) == 0
    before = path.read_bytes()

    def crash(*_args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", crash)
    values[0] = pf.table[0].max
    assert pf.save_from(values, len(values)) == -1
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["p.json"], "the temporary file was left behind"


def test_an_unreadable_file_falls_back_to_defaults_with_a_warning(tmp_path):
    path = tmp_path / "p.json"
    path.write_text("{ not json")
    pf = ParamFile(path)
    loaded = Values([0.0] * len(pf.table))
    pf.load_into(loaded, len(loaded))
    assert list(loaded) == [e.default for e in pf.table]
    assert pf.warnings and "unreadable" in pf.warnings[0]


def test_unknown_names_are_reported_not_loaded(tmp_path):
    path = tmp_path / "p.json"
    path.write_text(json.dumps({"params": {"NO_SUCH_PARAM": 1.0}}))
    pf = ParamFile(path)
    loaded = Values([0.0] * len(pf.table))
    pf.load_into(loaded, len(loaded))
    assert any("NO_SUCH_PARAM" in w for w in pf.warnings)


def test_a_parameter_set_over_mavlink_survives_a_restart(tmp_path):
    pytest.importorskip("pymavlink")
    from pymavlink import mavutil
    from sitl_client import Sitl

    name, value = "FS_LINK_TIMEOUT", 0.8
    s = Sitl(tmp_path)
    try:
        s.heartbeat()
        s.conn.mav.param_set_send(s.conn.target_system, 1, name.encode(), value,
                                  mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
        echo = s.recv("PARAM_VALUE", condition=lambda m: m.param_id == name)
        assert echo is not None and echo.param_value == pytest.approx(value)
    finally:
        s.stop()
    s = Sitl(tmp_path)
    try:
        s.heartbeat()
        s.conn.mav.param_request_read_send(s.conn.target_system, 1, name.encode(), -1)
        got = s.recv("PARAM_VALUE", condition=lambda m: m.param_id == name)
        assert got is not None and got.param_value == pytest.approx(value)
    finally:
        s.stop()
