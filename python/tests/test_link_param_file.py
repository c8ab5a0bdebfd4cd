"""`quetzal gcs URL param load FILE` reads its file as strictly as the SITL reads its own.

Each bad file is refused before anything is sent, in one line naming the parameter, with exit 2;
none is a traceback (a 400-digit integer once was an OverflowError, 100,000 nested ``[`` a
RecursionError). The SITL's own file (``{"params": {...}}``) uploads as it stands.
"""

import json

import pytest

from quetzal.cli import main
from quetzal.link.errors import ParamError
from quetzal.link.param_file import TableEntry, read_param_file

TABLE = [TableEntry("FS_LINK_TIMEOUT", "link.timeout_s", "s", False, 0.1, 60, 0.5),
         TableEntry("ARM_CHECKS", "supervisor.arm_checks", "", True, 0, 255, 255)]


def write(tmp_path, text):
    f = tmp_path / "p.json"
    if isinstance(text, bytes):
        f.write_bytes(text)
    else:
        f.write_text(text)
    return f


@pytest.mark.parametrize("text, words", [
    ('{"ARM_CHECKS": false}', "ARM_CHECKS = false"),
    ('{"ARM_CHECKS": true}', "ARM_CHECKS = true"),
    ('{"FS_LINK_TIMEOUT": null}', "FS_LINK_TIMEOUT"),
    ('{"FS_LINK_TIMEOUT": [0.5]}', "FS_LINK_TIMEOUT"),
    ('{"FS_LINK_TIMEOUT": NaN}', "FS_LINK_TIMEOUT"),
    ('{"FS_LINK_TIMEOUT": -Infinity}', "FS_LINK_TIMEOUT"),
    ('{"FS_LINK_TIMEOUT": 1e400}', "FS_LINK_TIMEOUT"),
    ('{"ARM_CHECKS": 1' + "0" * 400 + "}", "ARM_CHECKS"),
    ('{"ARM_CHECKS": 1, "ARM_CHECKS": 0}', "ARM_CHECKS appears twice"),
    ('{"params": {"ARM_CHECKS": false}}', "ARM_CHECKS = false"),
    ('{"params": [1]}', "params"),
    ('{"kind": "quetzal_sitl_params", "format_version": 2, "params": {}}', "format_version"),
    ('{"kind": "firmware_params", "format_version": 1, "firmware": {"gyro": {"cal_bias": [1' + "0" * 400 + "]}}}",
     "cal_bias[0]"),
])
def test_a_bad_value_is_refused_by_name(tmp_path, text, words):
    with pytest.raises(ParamError, match=words.replace("[", r"\[")) as err:
        read_param_file(write(tmp_path, text), TABLE)
    assert "\n" not in str(err.value) and len(str(err.value)) < 300


@pytest.mark.parametrize("text, words", [
    ("[" * 100_000, "nested"),
    ('{"ARM_CHECKS": 1' + "0" * 5000 + "}", "digits"),
    (b'{"\xff": 1}', "not a text file"),
    ("", "not valid JSON"),
])
def test_an_unreadable_file_is_one_line(tmp_path, text, words):
    with pytest.raises(ParamError, match=words) as err:
        read_param_file(write(tmp_path, text), TABLE)
    assert "\n" not in str(err.value)


def test_a_directory_is_not_a_parameter_file(tmp_path):
    (tmp_path / "d.json").mkdir()
    with pytest.raises(ParamError, match="cannot read"):
        read_param_file(tmp_path / "d.json", TABLE)


def test_the_sitl_file_uploads_as_it_stands(tmp_path):
    doc = {"format_version": 1, "kind": "quetzal_sitl_params", "params": {"ARM_CHECKS": 3, "FS_LINK_TIMEOUT": 0.8}}
    assert read_param_file(write(tmp_path, json.dumps(doc)), TABLE) == {"ARM_CHECKS": 3.0, "FS_LINK_TIMEOUT": 0.8}
    assert read_param_file(write(tmp_path, json.dumps({"params": {"ARM_CHECKS": 3}})), TABLE) == {"ARM_CHECKS": 3.0}


@pytest.mark.parametrize("text", ['{"ARM_CHECKS": 1' + "0" * 400 + "}", "[" * 100_000, '{"ARM_CHECKS": false}'])
def test_param_load_refuses_before_it_connects_with_exit_2(tmp_path, capsys, text):
    code = main(["gcs", "udp:127.0.0.1:9", "--timeout", "1", "param", "load", str(write(tmp_path, text))])
    out, err = capsys.readouterr()
    assert code == 2, (out, err)
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in out + err
