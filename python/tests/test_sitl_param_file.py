"""The SITL's parameter file is strict: a mistyped, out-of-range or unreadable entry is refused by name.

Each bad file here is one the SITL once loaded silently (``"ARM_CHECKS": false`` turned every
arming check off), crashed on with a traceback (a 400-digit integer, 100,000 nested ``[``), or
one whose save left litter behind (temporary files after SIGKILL, a mode reset to 0600). The C
table (``qz_params_info`` / ``qz_params_set`` through quetzal.core) is the reference for what a
good value is.
"""

import json
import os
import signal
import stat
import subprocess
import sys
import textwrap

import pytest

from quetzal.core import ffi, lib
from quetzal.sitl.params_file import ParamFile, ParamFileError

DEFAULT_SCENARIO = "scenarios/sitl-stand.toml"
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


class Values(list):
    """Stands in for the C float array the firmware hands the store."""


def c_table():
    """(name, is_int, min, max, default) per index, read straight from the compiled core."""
    info = ffi.new("QzParamInfo *")
    rows = []
    for i in range(lib.qz_params_count()):
        assert lib.qz_params_info(i, info) == lib.QZ_OK
        rows.append((ffi.string(info.name).decode(), info.type == lib.QZ_PARAM_INT32,
                     float(info.min_value), float(info.max_value), float(info.default_value)))
    return rows


def index_of(name):
    i = lib.qz_params_find(name.encode())
    assert i >= 0, name
    return i


def write(path, doc_or_text):
    if isinstance(doc_or_text, (bytes, bytearray)):
        path.write_bytes(doc_or_text)
    else:
        path.write_text(doc_or_text if isinstance(doc_or_text, str) else json.dumps(doc_or_text))
    return path


def load(path, **kw):
    pf = ParamFile(path, **kw)
    values = Values(row[4] for row in c_table())
    pf.load_into(values, len(values))
    return pf, values


ARM_DEFAULT = 255.0


# --- exact types, by name -------------------------------------------------------------------------

def test_arm_checks_false_is_not_zero(tmp_path):
    path = write(tmp_path / "p.json", {"params": {"ARM_CHECKS": False}})
    pf, values = load(path)
    assert values[index_of("ARM_CHECKS")] == ARM_DEFAULT, "a boolean turned the arming checks off"
    assert any("ARM_CHECKS" in w and "boolean" in w for w in pf.warnings), pf.warnings
    with pytest.raises(ParamFileError, match="ARM_CHECKS"):
        ParamFile(path, strict=True)


@pytest.mark.parametrize("value, why", [
    ("fast", "string"), ([1.0], "list"), (None, "null"), ({"v": 1}, "object"), (True, "boolean"),
])
def test_a_value_that_is_not_a_number_is_warned_by_name_and_the_rest_loads(tmp_path, value, why):
    path = write(tmp_path / "p.json", {"params": {"FS_LINK_TIMEOUT": value, "EST_TAU_ACC": 0.25}})
    pf, values = load(path)
    assert values[index_of("EST_TAU_ACC")] == pytest.approx(0.25), "the good entry was dropped too"
    bad = [w for w in pf.warnings if "FS_LINK_TIMEOUT" in w]
    assert len(bad) == 1 and why in bad[0], pf.warnings
    assert all("\n" not in w for w in pf.warnings)
    with pytest.raises(ParamFileError, match="FS_LINK_TIMEOUT"):
        ParamFile(path, strict=True)


@pytest.mark.parametrize("text, why", [
    ('{"params": {"ARM_CHECKS": 2.5}}', "whole"),
    ('{"params": {"ARM_CHECKS": 256}}', "range"),
    ('{"params": {"ARM_CHECKS": -1}}', "range"),
    ('{"params": {"FS_LINK_TIMEOUT": 1e9}}', "range"),
    ('{"params": {"FS_LINK_TIMEOUT": NaN}}', "finite"),
    ('{"params": {"FS_LINK_TIMEOUT": Infinity}}', "finite"),
    ('{"params": {"FS_LINK_TIMEOUT": 1e400}}', "finite"),
    ('{"params": {"ARM_CHECKS": 1' + "0" * 400 + "}}", "range"),
])
def test_a_number_the_firmware_would_refuse_is_refused_by_name(tmp_path, text, why):
    path = write(tmp_path / "p.json", text)
    name = json.loads(text.replace("NaN", "0").replace("Infinity", "0"))["params"].popitem()[0]
    pf, values = load(path)
    i = index_of(name)
    assert values[i] == c_table()[i][4]
    assert any(name in w and why in w for w in pf.warnings), pf.warnings
    with pytest.raises(ParamFileError, match=name) as err:
        ParamFile(path, strict=True)
    assert "\n" not in str(err.value) and len(str(err.value)) < 300


def test_a_whole_float_is_an_integer_as_in_param_set(tmp_path):
    """3.0 for an INT32 parameter is taken, as PARAM_SET takes it (the wire carries floats)."""
    path = write(tmp_path / "p.json", '{"params": {"ARM_CHECKS": 3.0}}')
    pf, values = load(path, strict=True)
    assert values[index_of("ARM_CHECKS")] == 3.0 and not pf.warnings


def test_every_value_the_file_takes_the_firmware_takes(tmp_path):
    """qz_params_set (the C check of a PARAM_SET) accepts whatever the file accepted."""
    params = ffi.new("QzParams *")
    lib.qz_params_defaults(params)
    rows = c_table()
    candidates = [0, 1, -1, 0.5, 3.0, 1e-3, 255, 65535, 1e6, -1e6]
    for i, (name, _is_int, lo, hi, _default) in enumerate(rows):
        for value in [*candidates, lo, hi]:
            path = write(tmp_path / "p.json", {"params": {name: value}})
            pf, values = load(path)
            taken = not pf.warnings
            assert taken == (lib.qz_params_set(params, i, value) == lib.QZ_OK), (name, value, pf.warnings)
            if taken:
                assert values[i] == pytest.approx(value, rel=1e-6)


# --- the forms the docs show -----------------------------------------------------------------------

def test_the_plain_name_value_form_of_the_docs_loads(tmp_path):
    path = write(tmp_path / "p.json", {"ARM_CHECKS": 3, "FS_LINK_TIMEOUT": 0.8})
    pf, values = load(path, strict=True)
    assert values[index_of("ARM_CHECKS")] == 3.0
    assert values[index_of("FS_LINK_TIMEOUT")] == pytest.approx(0.8)
    assert not pf.warnings


def test_unknown_names_warn_by_name_but_do_not_refuse(tmp_path):
    path = write(tmp_path / "p.json", {"params": {"NO_SUCH_PARAM": 1.0, "ARM_CHECKS": 3}})
    pf, values = load(path, strict=True)
    assert values[index_of("ARM_CHECKS")] == 3.0
    assert [w for w in pf.warnings if "NO_SUCH_PARAM" in w]


@pytest.mark.parametrize("text, words", [
    ("[1, 2]", "object"),
    ('"ARM_CHECKS"', "object"),
    ('{"params": [1, 2]}', "must be an object"),
    ('{"params": {}, "kind": "firmware_params"}', "kind"),
    ('{"params": {}, "format_version": 2}', "format_version"),
    ('{"params": {"ARM_CHECKS": 1, "ARM_CHECKS": 0}}', "twice"),
])
def test_a_wrong_top_level_form_is_refused_in_one_line(tmp_path, text, words):
    path = write(tmp_path / "p.json", text)
    pf, values = load(path)
    assert values[index_of("ARM_CHECKS")] == ARM_DEFAULT
    assert any(words in w for w in pf.warnings), pf.warnings
    with pytest.raises(ParamFileError, match=words):
        ParamFile(path, strict=True)


# --- files that cannot be read at all: one line, never a traceback ---------------------------------

@pytest.mark.parametrize("make, words", [
    (lambda p: write(p, "[" * 100_000), "nested"),
    (lambda p: write(p, '{"params": {"ARM_CHECKS": 1' + "0" * 400), "JSON"),
    (lambda p: write(p, '{"params": {"ARM_CHECKS": 1' + "0" * 5000 + "}}"), "digits"),
    (lambda p: write(p, b'{"params": {"\xff\xfe": 1}}'), "UTF-8"),
    (lambda p: write(p, "{ not json"), "JSON"),
    (lambda p: write(p, ""), "JSON"),
    (lambda p: p.mkdir(), "directory"),
])
def test_an_unreadable_file_is_one_line_and_no_traceback(tmp_path, make, words):
    path = tmp_path / "p.json"
    make(path)
    pf, values = load(path)
    assert list(values) == [row[4] for row in c_table()]
    assert len(pf.warnings) == 1 and words in pf.warnings[0] and "\n" not in pf.warnings[0], pf.warnings
    with pytest.raises(ParamFileError, match=words) as err:
        ParamFile(path, strict=True)
    assert "\n" not in str(err.value) and len(str(err.value)) < 300


def test_the_engine_refuses_a_bad_file_as_a_sitl_error(tmp_path):
    from quetzal.sitl.engine import Engine, SitlError

    path = write(tmp_path / "p.json", {"params": {"ARM_CHECKS": False, "FS_LINK_TIMEOUT": "x"}})
    with pytest.raises(SitlError, match=r"ARM_CHECKS.*\(and 1 more\)"):
        Engine(os.path.join(ROOT, DEFAULT_SCENARIO), path)


def test_quetzal_sitl_refuses_a_bad_file_with_exit_2_and_one_line(tmp_path):
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    path = write(tmp_path / "p.json", {"params": {"ARM_CHECKS": False}})
    r = subprocess.run([sys.executable, "-m", "quetzal.cli", "sitl", os.path.join(ROOT, DEFAULT_SCENARIO),
                        "--quiet", "--duration", "1", "--gcs", f"udp:127.0.0.1:{port}", "--params", str(path)],
                       cwd=tmp_path, capture_output=True, text=True, timeout=30)  # refused before it runs
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "ARM_CHECKS" in lines[0] and "Traceback" not in r.stderr + r.stdout, r.stderr


# --- saving -----------------------------------------------------------------------------------------

def test_a_good_file_round_trips_with_the_c_types(tmp_path):
    rows = c_table()
    pf = ParamFile(tmp_path / "p.json")
    values = Values(row[4] for row in rows)
    for i, (_name, is_int, lo, hi, _d) in enumerate(rows):
        if hi > lo:  # a value away from the default, whole for an integer
            values[i] = float(int((lo + hi) / 2)) if is_int else float(ffi.cast("float", (2 * lo + hi) / 3))
    assert pf.save_from(values, len(values)) == 0
    saved = json.loads((tmp_path / "p.json").read_text())["params"]
    assert set(saved) == {row[0] for row in rows}
    for name, is_int, *_ in rows:
        assert type(saved[name]) is (int if is_int else float), name
    fresh, loaded = load(tmp_path / "p.json", strict=True)
    assert list(loaded) == list(values) and not fresh.warnings


def test_the_file_keeps_its_mode_across_saves(tmp_path):
    path = tmp_path / "p.json"
    pf = ParamFile(path)
    values = Values(row[4] for row in c_table())
    assert pf.save_from(values, len(values)) == 0
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask, "a new file gets the usual mode"
    path.chmod(0o640)
    assert pf.save_from(values, len(values)) == 0
    assert stat.S_IMODE(path.stat().st_mode) == 0o640


def test_temporary_files_left_by_a_sigkill_are_removed_on_the_next_start(tmp_path):
    path = tmp_path / "p.json"
    write(path, {"params": {"ARM_CHECKS": 3}})
    child = textwrap.dedent(f"""
        import os, signal
        from quetzal.sitl.params_file import ParamFile
        pf = ParamFile({str(path)!r})
        os.replace = lambda *a: os.kill(os.getpid(), signal.SIGKILL)   # killed mid-save
        pf.save_from([0.0] * len(pf.table), len(pf.table))
    """)
    for _ in range(3):
        r = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True, timeout=60)
        assert r.returncode == -signal.SIGKILL, r.stderr
    (tmp_path / ".params-k3x9_q2a.json").write_text("{}")  # what the old mkstemp naming left behind
    (tmp_path / "notes.json").write_text("{}")
    assert len(list(tmp_path.iterdir())) > 3
    pf, values = load(path, strict=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.json", "p.json"]
    assert values[index_of("ARM_CHECKS")] == 3.0, "the kill lost the previous set"


@pytest.mark.parametrize("where", ["parent is a file", "path is a directory"])
def test_a_save_that_cannot_happen_returns_minus_one_without_raising(tmp_path, where):
    if where == "parent is a file":  # root ignores directory permissions; a file as parent stops anyone
        (tmp_path / "f").write_text("")
        path = tmp_path / "f" / "p.json"
    else:
        path = tmp_path / "p.json"
        path.mkdir()
    pf = ParamFile(path)
    values = Values(row[4] for row in c_table())
    assert pf.save_from(values, len(values)) == -1
    assert pf.saves == 0 and pf.save_error and "\n" not in pf.save_error


def test_a_full_disk_returns_minus_one_and_leaves_no_temporary_file(tmp_path, monkeypatch):
    path = tmp_path / "p.json"
    pf = ParamFile(path)
    values = Values(row[4] for row in c_table())

    def full(*_args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    assert pf.save_from(values, len(values)) == -1
    assert list(tmp_path.iterdir()) == []


def test_a_value_that_cannot_be_written_returns_minus_one(tmp_path):
    pf = ParamFile(tmp_path / "p.json")
    values = Values(row[4] for row in c_table())
    values[index_of("ARM_CHECKS")] = float("nan")
    assert pf.save_from(values, len(values)) == -1
    assert not (tmp_path / "p.json").exists()


def test_the_save_callback_fails_quietly_through_cffi(tmp_path, capfd, monkeypatch):
    """cffi prints a traceback (through sys.unraisablehook) for an exception in a callback; the
    store must not raise one."""
    from quetzal.sitl.engine import Engine

    (tmp_path / "f").write_text("")
    engine = Engine(os.path.join(ROOT, DEFAULT_SCENARIO), tmp_path / "f" / "p.json")
    n = lib.qz_params_count()
    values = ffi.new("float[]", [row[4] for row in c_table()])
    unraisable = []
    monkeypatch.setattr(sys, "unraisablehook", unraisable.append)  # pytest's own hook would hide it
    capfd.readouterr()
    assert engine._save_cb(ffi.NULL, values, n) == -1
    out, err = capfd.readouterr()
    assert not unraisable and "Traceback" not in out + err and err == ""
