"""`quetzal gcs URL ACTION` against the fake vehicle over loopback UDP."""

import json

import pytest
from fake_vehicle import KILL, FakeVehicle, free_udp_port

from quetzal.cli import main


class Vehicle:
    """A fake vehicle sending to a port where `quetzal gcs udp:...` will listen."""

    def __init__(self, **kw):
        self.port = free_udp_port()
        self.url = f"udp:127.0.0.1:{self.port}"
        self.fake = FakeVehicle(f"udpout:127.0.0.1:{self.port}", **kw)

    def __enter__(self):
        self.fake.__enter__()
        return self

    def __exit__(self, *exc):
        self.fake.__exit__(*exc)

    def gcs(self, *args):
        return main(["gcs", self.url, "--timeout", "3", "--reply-timeout", "0.2", *args])


@pytest.fixture
def vehicle():
    with Vehicle() as v:
        yield v


def test_arm_disarm_kill(vehicle, capsys):
    assert vehicle.gcs("arm") == 0
    assert vehicle.fake.armed
    assert vehicle.gcs("disarm") == 0
    assert not vehicle.fake.armed
    assert vehicle.gcs("kill") == 0
    assert vehicle.fake.commands[-1].param2 == KILL
    out = capsys.readouterr().out.splitlines()
    assert out == ["arm: MAV_RESULT_ACCEPTED", "disarm: MAV_RESULT_ACCEPTED", "kill: MAV_RESULT_ACCEPTED"]


def test_motor_test_maps_duty_to_throttle_percent(vehicle, capsys):
    assert vehicle.gcs("motor-test", "2", "7.5", "1.5") == 0
    assert vehicle.fake.motor_test == (2, 50.0, 1.5)
    assert "50 % throttle" in capsys.readouterr().out


def test_a_denied_motor_test_exits_1_with_the_result(vehicle, capsys):
    vehicle.gcs("arm")
    assert vehicle.gcs("motor-test", "1", "6", "1") == 1
    err = capsys.readouterr().err.strip()
    assert err == ("quetzal gcs: error: MAV_CMD_DO_MOTOR_TEST: the vehicle answered MAV_RESULT_DENIED "
                   "(Motor test refused: armed)")


def test_param_get_and_set(vehicle, capsys):
    assert vehicle.gcs("param", "get", "FS_TIMEOUT") == 0
    assert vehicle.gcs("param", "set", "FS_TIMEOUT", "2") == 0
    assert vehicle.fake.params["FS_TIMEOUT"][0] == 2.0
    assert capsys.readouterr().out.splitlines() == ["FS_TIMEOUT = 0.5", "FS_TIMEOUT = 2 (was 0.5)"]


def test_a_rejected_set_shows_the_kept_value(vehicle, capsys):
    assert vehicle.gcs("param", "set", "FS_TIMEOUT", "99") == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["quetzal gcs: error: FS_TIMEOUT: the vehicle rejected 99 and kept 0.5"]


def test_param_load_sets_each_and_reports_failures(vehicle, tmp_path, capsys):
    good = tmp_path / "good.json"
    good.write_text(json.dumps({"FS_TIMEOUT": 1.0, "FS_ACTION": 1}))
    assert vehicle.gcs("param", "load", str(good)) == 0
    assert vehicle.fake.params["FS_TIMEOUT"][0] == 1.0 and vehicle.fake.params["FS_ACTION"][0] == 1
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"GYRO_BIAS_X": 5.0, "GYRO_BIAS_Y": 500.0}))
    assert vehicle.gcs("param", "load", str(bad)) == 1
    err = capsys.readouterr().err
    assert "GYRO_BIAS_Y: the vehicle rejected 500 and kept 0" in err
    assert err.strip().splitlines()[-1] == f"quetzal gcs: error: 1 of 2 parameters from {bad} not set"
    assert vehicle.fake.params["GYRO_BIAS_X"][0] == 5.0


def test_no_vehicle_is_a_one_line_error(capsys):
    url = f"udp:127.0.0.1:{free_udp_port()}"
    assert main(["gcs", url, "--timeout", "0.2", "arm"]) == 1
    assert capsys.readouterr().err.strip() == f"quetzal gcs: error: no heartbeat from a vehicle on {url} within 0.2 s"


@pytest.mark.parametrize("args, words", [
    (["tcp:1.2.3.4:5", "arm"], "unknown link type"),
    (["udp:127.0.0.1:14550", "motor-test", "5", "6", "1"], "must be in [1, 4]"),
    (["udp:127.0.0.1:14550", "motor-test", "1", "12", "1"], "DUTY_PCT must be in [5, 10]"),
    (["udp:127.0.0.1:14550", "param", "set", "X", "abc"], "not a number"),
    (["udp:127.0.0.1:14550", "param", "load", "/no/such/file.json"], "cannot read"),
    (["udp:127.0.0.1:14550", "jump"], "invalid choice"),
])
def test_bad_input_exits_2_with_one_line(args, words, capsys):
    assert main(["gcs", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1


def test_signed_commands_reach_a_signing_vehicle(tmp_path):
    key = bytes(range(32))
    key_file = tmp_path / "link.key"
    key_file.write_text(key.hex())
    with Vehicle(signing_key=key) as v:
        assert v.gcs("--tries", "1", "arm") == 1          # unsigned: ignored, no ACK
        assert not v.fake.armed
        assert v.gcs("--signing-key", str(key_file), "arm") == 0
        assert v.fake.armed


def test_tlog_option_records_the_session(vehicle, tmp_path):
    path = tmp_path / "s.tlog"
    assert vehicle.gcs("--tlog", str(path), "arm") == 0
    assert path.stat().st_size > 0
