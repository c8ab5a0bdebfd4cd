"""`param load` of a `quetzal params` document through the firmware's own parameter table."""

import json
import math

import numpy as np
from fake_vehicle import FakeVehicle, free_udp_port, ml

from quetzal.calib import params as calib_params
from quetzal.cli import main
from quetzal.link.capacity import quetzal_stream_rates
from quetzal.link.param_file import firmware_table, values_from_document


def calibration_document():
    matrix = np.diag([0.98, 1.02, 1.01]) * 0.01
    return calib_params.params_document(
        {"format_version": 1, "kind": "gyro_calibration", "model": "full", "raw_unit": "counts",
         "matrix": matrix.tolist(), "bias": [511.0, 512.5, 510.0]},
        calib_params.default_chain(),
        {"motors": [{"motor": i + 1, "start_duty_pct": 5.4, "max_usable_duty_pct": 7.6} for i in range(4)]})


def test_every_setting_quetzal_params_writes_has_a_firmware_parameter():
    doc = calibration_document()
    values = values_from_document(doc)
    g = doc["firmware"]["gyro"]
    assert values["CAL_GYRO_M11"] == g["cal_matrix"][1][1]
    assert values["CAL_GYRO_B2"] == g["cal_bias"][2]
    assert values["ESC_MAX_DUTY4"] == 7.6
    assert len(values) == 9 + 3 + 3 + 3 + 3 + 4 + 4   # matrix, bias, zero, sensitivity, vref/fs/unit, esc


def test_the_stream_rates_are_the_SR_parameters():
    table = firmware_table()
    rates = quetzal_stream_rates({"SR_ATTITUDE": 25.0, "SR_SERVO_OUT": 10.0, "FS_LINK_TIMEOUT": 0.5}, table)
    assert rates == {"ATTITUDE": 25.0, "SERVO_OUTPUT_RAW": 10.0}


def test_param_load_uploads_a_calibration_to_a_vehicle_with_the_firmware_table(tmp_path, capsys):
    table = firmware_table()
    vehicle_params = {e.name: (e.default_value, ml.MAV_PARAM_TYPE_INT32 if e.is_integer else ml.MAV_PARAM_TYPE_REAL32,
                               e.min_value, e.max_value) for e in table}
    doc = calibration_document()
    f = tmp_path / "params.json"
    f.write_text(json.dumps(doc))
    port = free_udp_port()
    with FakeVehicle(f"udpout:127.0.0.1:{port}", params=vehicle_params) as v:
        code = main(["gcs", f"udp:127.0.0.1:{port}", "--reply-timeout", "0.3", "param", "load", str(f)])
        assert code == 0, capsys.readouterr().err
        expected = values_from_document(doc)
        for name, value in expected.items():
            assert math.isclose(v.params[name][0], value, rel_tol=1e-6), name
    assert capsys.readouterr().out.strip().endswith(f"set {len(expected)} parameters from {f}")
