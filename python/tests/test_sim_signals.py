"""A long simulation stops on SIGINT or SIGTERM within moments, says so in one line and leaves no
partial log; the chunked C run that makes this possible gives the run of one uninterrupted call,
bit for bit; and `quetzal sitl` stops on SIGTERM even with the smallest plant step the schema
allows and far faster than real time (issue #13, findings 3 and 6).

Synchronisation is by polling, never by a fixed sleep: a process is "running" once it has used
enough CPU time to be past its imports, and the deadlines below only detect a hang."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from quetzal import sim
from quetzal.core import ffi, lib
from quetzal.sim import runner, structs
from quetzal.sim.keys import MIN_PLANT_STEP_S
from quetzal.sim.log import FIELDS

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "scenarios"
QUETZAL = [sys.executable, "-m", "quetzal.cli"]
HANG_S = 20.0  # far beyond any prompt stop: only a process that ignores the signal reaches it
CLOCK_TICKS = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS  # utime + stime


def wait_until_busy(proc: subprocess.Popen, cpu_s: float = 2.0) -> None:
    """Until the process has used cpu_s of CPU (its imports take well under that)."""
    deadline = time.monotonic() + 60.0
    while cpu_seconds(proc.pid) < cpu_s:
        assert proc.poll() is None, f"exited early: {proc.communicate()}"
        assert time.monotonic() < deadline, "never got busy"
        time.sleep(0.05)


def stop(proc: subprocess.Popen, signum: int) -> tuple[int, str, str]:
    proc.send_signal(signum)
    try:
        out, err = proc.communicate(timeout=HANG_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail(f"still running {HANG_S:g} s after {signal.Signals(signum).name}")
    return proc.returncode, out, err


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_long_sim_stops_on_a_signal_with_one_line_and_no_log(signum, code, tmp_path):
    out = tmp_path / "o"
    # 1e5 s at 1 kHz logged once a second: a few minutes of work in one run, little memory.
    proc = subprocess.Popen([*QUETZAL, "sim", str(SCENARIOS / "sitl-stand.toml"), "--set", "scenario.duration_s=1e5",
                             "--set", "scenario.log_rate_hz=1", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_until_busy(proc)
    returncode, _, err = stop(proc, signum)
    lines = err.strip().splitlines()
    assert returncode == code and len(lines) == 1 and "Traceback" not in err, err
    assert signal.Signals(signum).name in lines[0]
    assert not out.exists() or list(out.iterdir()) == []  # no log.npz, no plot, no temporary file


def test_a_run_cut_into_pieces_is_the_run_of_one_piece():
    """A chunked run (7 ticks a call, so pieces end between log rows, inside a script's commands and
    between ESC frames) against the outputs of a single uninterrupted chunk (every tick in one
    qs_run_advance call) and of the one-call qs_run: every array equal, bit for bit."""
    scenario = sim.load_scenario(SCENARIOS / "stand-stabilized.toml")
    pieces = runner.run(scenario, chunk_ticks=7)
    whole = runner.run(scenario, chunk_ticks=2**62)
    one_call = _qs_run(scenario)
    for f in FIELDS:
        a, b = getattr(pieces, f.name), getattr(whole, f.name)
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), f.name
        if f.name in one_call:
            assert a.tobytes() == one_call[f.name].tobytes(), f.name
    assert np.any(pieces.armed) and len(pieces) > 100


def _qs_run(scenario) -> dict:
    """The run as one qs_run call (the runner before it was cut into pieces)."""
    built = structs.build(scenario)
    rows = lib.qs_log_rows(built.scenario)
    types = {"f8": "double *", "u1": "uint8_t *", "u2": "uint16_t *", "u4": "uint32_t *", "i1": "int8_t *"}
    arrays = {f.name: np.zeros((rows, *f.columns), f.dtype) for f in FIELDS if f.name != "gyro_rate"}
    log = ffi.new("QsLog *")
    log.capacity = rows
    keep = []
    for name, arr in arrays.items():
        keep.append(ffi.from_buffer(arr))
        setattr(log, name, ffi.cast(types[arr.dtype.str[1:]], keep[-1]))
    err = ffi.new("char[]", 256)
    assert lib.qs_run(built.scenario, log, err, 256) == 0
    return {name: arr[: log.count] for name, arr in arrays.items()}


def test_a_sitl_with_the_smallest_step_far_behind_real_time_stops_on_sigterm(tmp_path):
    # Asked for 10000x real time with 100 plant steps per firmware tick it cannot keep up; it must
    # still answer SIGTERM at once rather than sink into ever longer catch-up calls.
    text = (SCENARIOS / "sitl-stand.toml").read_text().replace(
        "seed = 1\n", f"seed = 1\nplant_step_s = {MIN_PLANT_STEP_S!r}\n", 1)
    scenario = tmp_path / "fine.toml"
    scenario.write_text(text)
    (tmp_path / "params.json").write_text(json.dumps({"params": {}}))
    proc = subprocess.Popen([*QUETZAL, "sitl", str(scenario), "--quiet", "--speed", "10000", "--gcs",
                             "udp:127.0.0.1:9", "--params", str(tmp_path / "params.json")],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_until_busy(proc, cpu_s=4.0)
    returncode, out, err = stop(proc, signal.SIGTERM)
    assert returncode == 0, (out, err)
    assert "stopped (SIGTERM)" in out and "Traceback" not in err
