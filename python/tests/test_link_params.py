"""The parameter protocol against the fake vehicle, and parameter files."""

import json
import struct

import pytest
from fake_vehicle import DEFAULT_PARAMS, VehicleLink, ml

from quetzal.link import ParamError
from quetzal.link.param_file import TableEntry, read_param_file, values_from_document
from quetzal.link.params import ParamClient, decode_value, encode_value


def client(link, **kw):
    link.wait_heartbeat(3.0)
    return ParamClient(link, timeout=0.2, **kw)


def test_fetch_all_recovers_indices_lost_from_the_list():
    with VehicleLink(drop_param_indices=(1, 4)) as (vehicle, link):
        params = client(link).fetch_all()
        assert set(params) == set(DEFAULT_PARAMS)
        assert params["MOT_TEST_MAX"].value == pytest.approx(0.3)
        assert params["TEL_ATT_HZ"].is_integer and params["TEL_ATT_HZ"].value == 20


def test_get_reads_one_by_name():
    with VehicleLink() as (vehicle, link):
        p = client(link).get("FS_TIMEOUT")
        assert (p.name, p.value, p.index) == ("FS_TIMEOUT", 0.5, 0)


def test_an_unknown_name_is_a_one_line_error():
    with VehicleLink() as (vehicle, link):
        with pytest.raises(ParamError, match="NO_SUCH: no such parameter"):
            client(link, tries=2).get("NO_SUCH")


def test_set_in_range_is_verified_by_the_echo():
    with VehicleLink() as (vehicle, link):
        p = client(link).set("FS_TIMEOUT", 1.25)
        assert p.value == 1.25 and vehicle.params["FS_TIMEOUT"][0] == 1.25


def test_a_rejected_set_names_the_value_kept():
    with VehicleLink() as (vehicle, link):
        with pytest.raises(ParamError) as err:
            client(link).set("FS_TIMEOUT", 9.0)
        assert str(err.value) == "FS_TIMEOUT: the vehicle rejected 9 and kept 0.5"
        assert vehicle.params["FS_TIMEOUT"][0] == 0.5


@pytest.mark.parametrize("bytewise", [False, True])
def test_integer_parameters_in_either_encoding(bytewise):
    with VehicleLink(bytewise=bytewise) as (vehicle, link):
        c = client(link)
        assert c.get("TEL_ATT_HZ").value == 20
        assert c.encoding == ("bytewise" if bytewise else "c_cast")
        assert c.set("TEL_ATT_HZ", 50).value == 50
        assert vehicle.params["TEL_ATT_HZ"][0] == 50
        with pytest.raises(ParamError, match="not a whole number"):
            c.set("TEL_ATT_HZ", 2.5)


def test_bytewise_encoding_is_the_integer_bytes():
    wire = encode_value(50, ml.MAV_PARAM_TYPE_INT32, "bytewise")
    assert struct.pack("<f", wire) == struct.pack("<i", 50)
    assert decode_value(wire, ml.MAV_PARAM_TYPE_INT32, "bytewise") == 50
    assert encode_value(50, ml.MAV_PARAM_TYPE_INT32, "c_cast") == 50.0


def test_flat_file_maps_names_to_values(tmp_path):
    f = tmp_path / "p.json"
    f.write_text(json.dumps({"FS_TIMEOUT": 1.0, "FS_ACTION": 1}))
    assert read_param_file(f) == {"FS_TIMEOUT": 1.0, "FS_ACTION": 1.0}


@pytest.mark.parametrize("text, words", [
    ("{", "not valid JSON"),
    ("[1, 2]", "expected a"),
    ('{"FS_TIMEOUT": "fast"}', "not a finite number"),
    ('{"A_NAME_LONGER_THAN_16": 1}', "not a parameter name"),
    ('{"kind": "firmware_params", "format_version": 1, "firmware": {"gyro": {"nope": 1}}}', "no firmware parameter"),
])
def test_bad_files_are_one_line_errors(tmp_path, text, words):
    f = tmp_path / "p.json"
    f.write_text(text)
    table = [TableEntry("CAL_GYRO_B0", "gyro.cal_bias[0]", "deg/s", False, -1000, 1000, 0)]
    with pytest.raises(ParamError, match=words):
        read_param_file(f, table)


def test_firmware_document_paths_map_through_the_table():
    table = [TableEntry(f"CAL_GYRO_B{i}", f"gyro.cal_bias[{i}]", "deg/s", False, -1e3, 1e3, 0) for i in range(3)]
    table += [TableEntry(f"ESC_MIN_DUTY{i + 1}", f"esc.min_duty_pct[{i}]", "%", False, 0.1, 90, 5) for i in range(4)]
    doc = {"kind": "firmware_params", "format_version": 1,
           "firmware": {"gyro": {"cal_bias": [1.5, -2.0, 0.25]}, "esc": {"min_duty_pct": [5.4, 5.4, 5.5, 6.0]}}}
    assert values_from_document(doc, table=table) == {
        "CAL_GYRO_B0": 1.5, "CAL_GYRO_B1": -2.0, "CAL_GYRO_B2": 0.25,
        "ESC_MIN_DUTY1": 5.4, "ESC_MIN_DUTY2": 5.4, "ESC_MIN_DUTY3": 5.5, "ESC_MIN_DUTY4": 6.0}
