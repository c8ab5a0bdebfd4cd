"""Issue 13's findings 6 and 7, one regression test each: outputs that were overwritten, NaN fits
that passed, numpy warnings on the terminal, quetzal sitl's errors on stdout with exit 1 and its
options that refused every value, a plot format found out after the work."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
from test_cli_bad_inputs import _gyro_csv, _gyro_json, _motors_csv, _noise_csv, _tlog

from quetzal.cli import main

ROOT = Path(__file__).resolve().parents[2]


def run(capsys, *argv):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    numeric = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    return code, out, err, numeric


def one_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    return lines[0]


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# --- outputs that were overwritten -----------------------------------------------------------


def test_gcs_tlog_that_exists_is_kept_without_force_and_replaced_with_it(tmp_path, capsys):
    tlog = tmp_path / "session.tlog"
    tlog.write_bytes(b"an earlier session")
    url = f"udp:127.0.0.1:{free_udp_port()}"
    code, _, err, _ = run(capsys, "gcs", url, "--tlog", tlog, "arm")
    assert code == 2 and "--force" in one_line(err) and tlog.read_bytes() == b"an earlier session"
    # With --force it is a new session's file (no vehicle answers: the work fails, exit 1).
    code, _, err, _ = run(capsys, "gcs", url, "--tlog", tlog, "--force", "--timeout", "0.05", "arm")
    assert code == 1 and b"an earlier session" not in tlog.read_bytes()


def test_log_plot_keeps_the_pngs_of_out_without_force(tmp_path, capsys):
    log = tmp_path / "s.tlog"
    log.write_bytes(_tlog())
    out = tmp_path / "plots"
    out.mkdir()
    (out / "esc.png").write_bytes(b"mine")
    code, _, err, _ = run(capsys, "log", "plot", log, "--out", out)
    assert code == 2 and "esc.png" in one_line(err) and (out / "esc.png").read_bytes() == b"mine"
    assert sorted(p.name for p in out.iterdir()) == ["esc.png"]
    code, _, _, _ = run(capsys, "log", "plot", log, "--out", out, "--force")
    assert code == 0 and (out / "esc.png").read_bytes()[:4] == b"\x89PNG"


def test_paper_keeps_its_figures_without_force(tmp_path, capsys):
    out = tmp_path / "paper"
    out.mkdir()
    (out / "paper.json").write_text("mine")
    code, _, err, _ = run(capsys, "paper", "--out", out)
    assert code == 2 and "paper.json" in one_line(err) and (out / "paper.json").read_text() == "mine"
    assert code == 2 and not (out / "fig10.png").exists()


def test_bench_json_that_exists_is_refused_before_the_bench_runs(tmp_path, capsys):
    js = tmp_path / "core.json"
    js.write_text("mine")
    code, out, err, _ = run(capsys, "bench", "core", "--json", js)
    assert code == 2 and "--force" in one_line(err) and out == "" and js.read_text() == "mine"


def test_a_name_from_inside_a_file_cannot_leave_the_output_folder():
    from quetzal.outputs import file_name

    for name in ("../../etc", "/abs/path", "..", "a/b", ".hidden", ""):
        safe = file_name(name, "scenario")
        assert "/" not in safe and not safe.startswith(".") and safe
        assert (Path("out/hil") / safe).resolve().parent == Path("out/hil").resolve()
    assert file_name("paper-rate-table") == "paper-rate-table"


# --- non-finite fits and numpy's warnings ------------------------------------------------------


def test_calibrate_motors_refuses_1e308_rpm_by_line_and_column_and_writes_nothing(tmp_path, capsys):
    bench = tmp_path / "bench.csv"
    bench.write_text(_motors_csv("rpm", "1e308"))
    out = tmp_path / "m.json"
    code, _, err, numeric = run(capsys, "calibrate", "motors", bench, "--out", out)
    line = one_line(err)
    assert code == 2 and "line 6" in line and "rpm" in line and not numeric and not out.exists()


@pytest.mark.parametrize("what, make, argv", [
    ("gyro", lambda: _gyro_csv("1e308"), ["calibrate", "gyro"]),
    ("latency", lambda: _gyro_csv("1e308"), ["calibrate", "latency"]),
    ("noise", lambda: _noise_csv("1e308"), ["noise"]),
])
def test_1e308_in_a_log_is_refused_by_name_without_numpy_warnings(tmp_path, capsys, what, make, argv):
    log = tmp_path / f"{what}.csv"
    log.write_text(make())
    code, _, err, numeric = run(capsys, *argv, log)
    line = one_line(err)
    assert code == 2 and not numeric and ("1e+308" in line or "1e308" in line)
    assert "raw_x" in line or "gyro_x" in line


def test_params_refuses_nan_naming_the_field(tmp_path, capsys):
    cal = tmp_path / "gyro.json"
    cal.write_text(_gyro_json("NaN"))
    code, _, err, _ = run(capsys, "params", cal, "--out", tmp_path / "p.json")
    assert code == 2 and "matrix[0][0]" in one_line(err) and not (tmp_path / "p.json").exists()


def test_params_refuses_a_value_beyond_the_firmware_float_range(tmp_path, capsys):
    cal = tmp_path / "gyro.json"
    cal.write_text(_gyro_json("1e308"))
    code, _, err, _ = run(capsys, "params", cal, "--out", tmp_path / "p.json")
    assert code == 2 and "cal_matrix[0][0]" in one_line(err) and not (tmp_path / "p.json").exists()


# --- quetzal sitl --------------------------------------------------------------------------------


@pytest.mark.parametrize("argv", [["--sysid", "999"], ["--gcs", "tcp:127.0.0.1:5760"],
                                  ["--bind", "192.0.2.1:0"], ["--gcs", "udp:127.0.0.1:99999"],
                                  ["no-such-scenario.toml"]])
def test_sitl_start_up_errors_are_one_line_on_stderr_with_exit_2(tmp_path, argv):
    r = subprocess.run([sys.executable, "-m", "quetzal.cli", "sitl", "--params", str(tmp_path / "p.json"), *argv],
                       capture_output=True, text=True, cwd=tmp_path, timeout=60)
    assert r.returncode == 2 and r.stdout == "" and len(r.stderr.splitlines()) == 1, (r.stdout, r.stderr)
    assert r.stderr.startswith("quetzal sitl: error: ")


def test_sitl_takes_duration_speed_latency_and_loss(tmp_path, capsys):
    code, out, err, _ = run(capsys, "sitl", "--duration", "0.2", "--speed", "20", "--latency", "0.02",
                            "--loss", "0.1", "--quiet", "--params", tmp_path / "p.json",
                            "--gcs", f"udp:127.0.0.1:{free_udp_port()}")
    assert code == 0, err
    assert "stopped" in out and "t = 0.2" in out


def test_sitl_warnings_go_to_stderr(tmp_path, capsys):
    params = tmp_path / "p.json"
    params.write_text(json.dumps({"format_version": 1, "kind": "quetzal_sitl_params",
                                  "params": {"NO_SUCH_PARAM": 1.0}}))
    code, out, err, _ = run(capsys, "sitl", "--duration", "0.05", "--speed", "50", "--quiet", "--params", params,
                            "--gcs", f"udp:127.0.0.1:{free_udp_port()}")
    assert code == 0 and "sitl: warning" not in out and "NO_SUCH_PARAM" in err


# --- a plot format found out after the work -------------------------------------------------------


@pytest.mark.parametrize("argv, make", [
    (["calibrate", "gyro"], _gyro_csv), (["calibrate", "latency"], _gyro_csv),
    (["calibrate", "motors"], _motors_csv),
])
def test_an_unknown_plot_format_is_exit_2_before_anything_is_written(tmp_path, capsys, argv, make):
    log = tmp_path / "in.csv"
    log.write_text(make())
    out = tmp_path / "cal.json"
    code, stdout, err, _ = run(capsys, *argv, log, "--out", out, "--plot", tmp_path / "x.xyz")
    assert code == 2 and ".xyz" in one_line(err) and stdout == "" and not out.exists()


# --- a port that cannot be opened -------------------------------------------------------------------


def test_gcs_serial_device_that_does_not_exist_is_bad_input(capsys):
    code, _, err, _ = run(capsys, "gcs", "serial:/nonexistent/tty:57600", "arm")
    assert code == 2 and "/nonexistent/tty" in one_line(err)
