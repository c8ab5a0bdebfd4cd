"""Every `quetzal` subcommand against a table of bad inputs: each row must exit 2 with exactly one
line on stderr, no traceback anywhere, and no file changed (issue 13).

The commands are listed from the parser, so a subcommand added without rows here fails
``test_every_subcommand_has_rows``. The inputs are small synthetic files written once per module;
each row runs in its own empty folder (the working directory too, so that default outputs such as
out/paper land there) with its outputs' folder snapshotted (bytes and mtimes) before and after.
"""

from __future__ import annotations

import argparse
import struct
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from quetzal.cli import build_parser, main

# -------------------------------------------------------------------------------------------
# Inputs


def _gyro_csv(cell=None) -> str:
    """A rate-table run about x, then y, then z (0, 20, 40, -20 deg/s for 6 s apiece at 20 Hz); ``cell``
    replaces raw_x of one row in the middle."""
    rng = np.random.default_rng(5)
    lines = ["t,ref_x,ref_y,ref_z,raw_x,raw_y,raw_z"]
    k = 0
    for axis in range(3):
        for r in np.repeat([0.0, 20.0, 40.0, -20.0], 120):
            ref = np.zeros(3)
            ref[axis] = r
            raw = 0.64 * ref + [0.27, -0.09, 9.0] + 0.05 * rng.standard_normal(3)
            lines.append(f"{k / 20:.2f},{ref[0]},{ref[1]},{ref[2]},{raw[0]:.4f},{raw[1]:.4f},{raw[2]:.4f}")
            k += 1
    if cell is not None:
        parts = lines[200].split(",")
        parts[4] = cell
        lines[200] = ",".join(parts)
    return "\n".join(lines) + "\n"


def _acc_csv(cell=None) -> str:
    """Six still orientations, 4 s apiece at 50 Hz in m/s^2, with 1 s of handling before each."""
    rng = np.random.default_rng(6)
    lines = ["t,acc_x,acc_y,acc_z"]
    k = 0
    for axis in range(3):
        for sign in (1.0, -1.0):
            for i in range(250):
                f = np.zeros(3)
                f[axis] = 9.80665 * sign
                f += (3.0 if i < 50 else 0.01) * rng.standard_normal(3)
                lines.append(f"{k / 50:.3f},{f[0]:.5f},{f[1]:.5f},{f[2]:.5f}")
                k += 1
    if cell is not None:
        parts = lines[120].split(",")
        parts[2] = cell
        lines[120] = ",".join(parts)
    return "\n".join(lines) + "\n"


def _motors_csv(column="rpm", cell=None) -> str:
    rows = [(5.0, 0, 0.0), (5.5, 800, 0.05), (6.0, 2000, 0.3), (6.5, 3500, 0.8), (7.0, 4800, 1.5),
            (7.5, 6000, 2.3)]
    lines = ["motor,duty_pct,rpm,thrust_n"]
    for i, (d, r, f) in enumerate(rows):
        cells = {"duty_pct": d, "rpm": r, "thrust_n": f}
        if cell is not None and i == 4:
            cells[column] = cell
        lines.append(f"1,{cells['duty_pct']},{cells['rpm']},{cells['thrust_n']}")
    return "\n".join(lines) + "\n"


def _noise_csv(cell=None) -> str:
    """20 s of a still IMU at 100 Hz, white noise on every axis."""
    rng = np.random.default_rng(7)
    data = 0.001 * rng.standard_normal((2000, 6)) + [0, 0, 0, 0, 0, -9.81]
    lines = ["t,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,acc_x_mps2,acc_y_mps2,acc_z_mps2"]
    lines += [f"{k / 100:.2f}," + ",".join(f"{v:.6f}" for v in row) for k, row in enumerate(data)]
    if cell is not None:
        parts = lines[700].split(",")
        parts[1] = cell
        lines[700] = ",".join(parts)
    return "\n".join(lines) + "\n"


def _gyro_json(matrix_cell="0.0111") -> str:
    return ('{"format_version": 1, "kind": "gyro_calibration", "model": "full", "raw_unit": "counts", '
            f'"bias": [420.0, 421.0, 419.0], "matrix": [[{matrix_cell}, 0, 0], [0, 0.0111, 0], [0, 0, 0.0111]]}}\n')


def _tlog() -> bytes:
    from quetzal.link.mav import mavutil

    ml = mavutil().mavlink

    class Sink:
        def write(self, buf):
            pass

    mav = ml.MAVLink(Sink(), srcSystem=1, srcComponent=1)
    out = bytearray()
    for k in range(20):
        msg = (ml.MAVLink_heartbeat_message(ml.MAV_TYPE_QUADROTOR, ml.MAV_AUTOPILOT_GENERIC, 0, 0, 4, 3)
               if k % 10 == 0 else ml.MAVLink_attitude_message(k * 100, 0.01 * k, 0.0, 0.0, 0, 0, 0))
        out += struct.pack(">Q", int((1_700_000_000.0 + 0.1 * k) * 1e6)) + msg.pack(mav)
        mav.seq = (mav.seq + 1) % 256
    return bytes(out)


def _sim_log(folder: Path) -> bytes:
    """A real simulator log.npz of a short rate-table run, as bytes (for truncating)."""
    from quetzal import sim

    sc = sim.parse_scenario({"scenario": {"duration_s": 1.0, "seed": 3},
                             "mount": {"kind": "rate_table", "table_axis_body": "x",
                                       "profile": [{"t_s": 0.0, "rate_dps": 0.0}, {"t_s": 0.5, "rate_dps": 10.0}]},
                             "firmware": {"rate_hz": 100.0, "estimator": "paper"}}, "short")
    log = sim.run(sc)
    log.save(folder / "short.npz")
    return (folder / "short.npz").read_bytes()


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("inputs")
    garbage = np.random.default_rng(8).integers(0, 256, 4096, dtype=np.uint8).tobytes()
    texts = {
        "gyro.csv": _gyro_csv(), "gyro_1e308.csv": _gyro_csv("1e308"), "gyro_nan.csv": _gyro_csv("nan"),
        "gyro_trunc.csv": _gyro_csv()[:3000].rsplit(",", 1)[0] + ",",
        "acc.csv": _acc_csv(), "acc_1e308.csv": _acc_csv("1e308"), "acc_nan.csv": _acc_csv("nan"),
        "motors.csv": _motors_csv(), "motors_1e308.csv": _motors_csv("rpm", "1e308"),
        "motors_nan.csv": _motors_csv("rpm", "nan"), "motors_thrust_1e308.csv": _motors_csv("thrust_n", "1e308"),
        "motors_trunc.csv": _motors_csv()[:60],
        "noise.csv": _noise_csv(), "noise_1e308.csv": _noise_csv("1e308"), "noise_nan.csv": _noise_csv("nan"),
        "noise_trunc.csv": _noise_csv()[:5000].rsplit(",", 2)[0],
        "gyro.json": _gyro_json(), "gyro_nan.json": _gyro_json("NaN"), "gyro_inf.json": _gyro_json("Infinity"),
        "gyro_1e308.json": _gyro_json("1e308"), "gyro_trunc.json": _gyro_json()[:70],
        "motors_nan.json": '{"motors": [{"motor": 1, "start_duty_pct": NaN, "max_usable_duty_pct": 7.6}]}\n',
        "acc_nan.json": '{"format_version": 1, "kind": "acc_calibration", "raw_unit": "m/s^2", '
                        '"bias": [0, 0, NaN], "matrix": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}\n',
        "latency_nan.json": '{"format_version": 1, "kind": "latency_calibration", "delay_s": NaN}\n',
        "latency.json": '{"format_version": 1, "kind": "latency_calibration", "delay_s": 0.004}\n',
        "params_nan.json": '{"FS_LINK_TIMEOUT": NaN}\n', "params_trunc.json": '{"FS_LINK_TIMEOUT": 1',
        "key_garbage.txt": "not a key\n",
        "empty.csv": "", "empty.json": "", "header_only.csv": "t,ref_x,ref_y,ref_z,raw_x,raw_y,raw_z\n",
    }
    for name, text in texts.items():
        (d / name).write_text(text, encoding="utf-8")
    blobs = {"garbage.bin": garbage, "garbage.csv": garbage, "garbage.json": garbage, "garbage.tlog": garbage,
             "garbage.npz": b"PK\x03\x04" + garbage, "empty.npz": b"", "empty.tlog": b"",
             "nonutf8.csv": b"t,ref_x,ref_y,ref_z,raw_x,raw_y,raw_z\n0,\xff\xfe,0,0,1,2,3\n1,0,0,0,1,2,3\n",
             "nonutf8.json": b'{"kind": "\xff\xfe"}\n', "nonutf8.toml": b"[scenario]\nname = \"\xff\xfe\"\n",
             "garbage.toml": garbage, "tlog_trunc.tlog": _tlog()[:12]}
    for name, blob in blobs.items():
        (d / name).write_bytes(blob)
    (d / "adir").mkdir()
    (d / "afile").write_text("a file, not a folder\n")
    (d / "trunc.npz").write_bytes(_sim_log(d)[:2000])
    (d / "short.npz").unlink()
    return d


# -------------------------------------------------------------------------------------------
# The table: (command, argv, files made in the row's folder first). {in} is the inputs folder,
# {tmp} the row's own; `pre` files exist before the run (an output that must not be overwritten).

PAPER = ["paper", "--out", "{tmp}/paper"]
SITL = ["sitl", "--params", "{tmp}/p.json"]
GCS = ["gcs", "udp:127.0.0.1:14599"]
BAD_NUMBERS = ("nan", "inf", "-inf", "1e308", "-1", "0", "abc")


def rows():
    out = []

    def add(cmd, argv, pre=(), id=None):
        out.append(pytest.param(cmd, list(argv), tuple(pre), id=id or " ".join(argv)))

    # paper
    for v in ("nan", "inf", "-1", "0", "1e308", "fast"):
        add("paper", PAPER + ["--ramp-rate", v])
    add("paper", PAPER + ["--noise", "-1"])
    add("paper", PAPER + ["--noise", "nan"])
    add("paper", PAPER + ["--seed", "-1"])
    add("paper", PAPER + ["--seed", "1.5"])
    add("paper", ["paper", "--out", "{in}/afile/sub"])
    add("paper", PAPER, pre=["paper/fig11.png"], id="paper --out existing")
    add("paper", ["paper"], pre=["out/paper/paper.json"], id="paper default out existing")
    add("paper", PAPER + ["--frobnicate"])

    # sim: only what does not depend on the scenario work going on elsewhere
    add("sim", ["sim", "{in}/nope.toml", "--out", "{tmp}/s"])
    add("sim", ["sim", "no-such-scenario", "--out", "{tmp}/s"])
    add("sim", ["sim", "paper-open-loop-stand", "--set", "scenario.no_such_key=1", "--out", "{tmp}/s"])
    add("sim", ["sim", "paper-open-loop-stand", "--set", "scenario.duration_s=abc", "--out", "{tmp}/s"])
    add("sim", ["sim", "paper-open-loop-stand", "--seed", "-1", "--out", "{tmp}/s"])
    add("sim", ["sim", "paper-open-loop-stand", "--frobnicate"])

    # hil
    add("hil", ["hil", "{in}/nope.toml", "--out", "{tmp}/h"])
    add("hil", ["hil", "paper-open-loop-stand", "--set", "scenario.no_such_key=1", "--out", "{tmp}/h"])
    add("hil", ["hil", "paper-open-loop-stand", "--params", "{in}/nope.json", "--out", "{tmp}/h"])
    add("hil", ["hil", "paper-open-loop-stand", "--frobnicate"])

    # sitl
    add("sitl", SITL + ["{in}/nope.toml"])
    add("sitl", SITL + ["{in}/garbage.toml"])
    add("sitl", SITL + ["{in}/adir"])
    for v in ("0", "256", "999", "x"):
        add("sitl", SITL + ["--sysid", v])
    for v in ("tcp:127.0.0.1:5760", "udp:127.0.0.1:99999", "udp:", "127.0.0.1:14550"):
        add("sitl", SITL + ["--gcs", v])
    for v in ("nonsense", "127.0.0.1:99999", "192.0.2.1:0"):
        add("sitl", SITL + ["--bind", v])
    for opt in ("--duration", "--speed"):
        for v in ("0", "-1", "nan", "inf", "abc"):
            add("sitl", SITL + [opt, v])
    for v in ("-1", "nan", "inf"):
        add("sitl", SITL + ["--latency", v])
    for v in ("1", "-0.5", "nan"):
        add("sitl", SITL + ["--loss", v])
    add("sitl", SITL + ["--serial", "--baud", "0"])
    add("sitl", SITL + ["--serial", "--payload", "0"])
    add("sitl", SITL + ["--signing-key", "{in}/nope.key"])
    add("sitl", SITL + ["--signing-key", "{in}/key_garbage.txt"])
    add("sitl", SITL + ["--signing-key", "{in}/garbage.bin"])
    add("sitl", SITL + ["--frobnicate"])

    # calibrate gyro / latency / acc: the same file rows, then their options
    for what, good, bad_cells in (("gyro", "gyro.csv", ("gyro_1e308.csv", "gyro_nan.csv")),
                                  ("latency", "gyro.csv", ("gyro_1e308.csv", "gyro_nan.csv")),
                                  ("acc", "acc.csv", ("acc_1e308.csv", "acc_nan.csv"))):
        cmd = f"calibrate {what}"
        base = ["calibrate", what]
        for name in ("nope.csv", "adir", "empty.csv", "header_only.csv", "garbage.csv", "garbage.bin",
                     "nonutf8.csv", "gyro_trunc.csv", "garbage.npz", "empty.npz", "trunc.npz", *bad_cells):
            add(cmd, base + [f"{{in}}/{name}", "--out", "{tmp}/cal.json"])
        good_in = f"{{in}}/{good}"
        add(cmd, base + [good_in, "--out", "{tmp}/cal.json"], pre=["cal.json"], id=f"{cmd} --out existing")
        add(cmd, base + [good_in, "--plot", "{tmp}/cal.png"], pre=["cal.png"], id=f"{cmd} --plot existing")
        add(cmd, base + [good_in, "--out", "{tmp}/nodir/cal.json"])
        add(cmd, base + [good_in, "--out", "{in}/afile/cal.json"])
        add(cmd, base + [good_in, "--plot", "{tmp}/cal.xyz"])
        add(cmd, base + [good_in, "--plot", "{tmp}/noext"])
        add(cmd, base + [good_in, "--raw-unit", "furlongs"])
        add(cmd, base + [good_in, "--frobnicate"])
        add(cmd, base)
    for v in BAD_NUMBERS:
        add("calibrate gyro", ["calibrate", "gyro", "{in}/gyro.csv", "--tolerance", v])
    add("calibrate gyro", ["calibrate", "gyro", "{in}/gyro.csv", "--min-plateau", "nan"])
    add("calibrate gyro", ["calibrate", "gyro", "{in}/gyro.csv", "--settle", "-1"])
    add("calibrate gyro", ["calibrate", "gyro", "{in}/gyro.csv", "--model", "magic"])
    for v in BAD_NUMBERS:
        add("calibrate latency", ["calibrate", "latency", "{in}/gyro.csv", "--max-delay", v])
    add("calibrate latency", ["calibrate", "latency", "{in}/gyro.csv", "--axis", "w"])
    for v in BAD_NUMBERS:
        add("calibrate acc", ["calibrate", "acc", "{in}/acc.csv", "--gravity", v])
    add("calibrate acc", ["calibrate", "acc", "{in}/acc.csv", "--min-still", "0"])

    # calibrate motors
    cmd, base = "calibrate motors", ["calibrate", "motors"]
    for name in ("nope.csv", "adir", "empty.csv", "garbage.csv", "garbage.bin", "nonutf8.csv", "motors_trunc.csv",
                 "motors_1e308.csv", "motors_nan.csv", "motors_thrust_1e308.csv", "gyro.csv"):
        add(cmd, base + [f"{{in}}/{name}", "--out", "{tmp}/m.json"])
    add(cmd, base + ["{in}/motors.csv", "--out", "{tmp}/m.json"], pre=["m.json"], id="motors --out existing")
    add(cmd, base + ["{in}/motors.csv", "--plot", "{tmp}/m.png"], pre=["m.png"], id="motors --plot existing")
    add(cmd, base + ["{in}/motors.csv", "--out", "{tmp}/nodir/m.json"])
    add(cmd, base + ["{in}/motors.csv", "--plot", "{tmp}/m.xyz"])
    for v in BAD_NUMBERS:
        add(cmd, base + ["{in}/motors.csv", "--mass-kg", v])
    add(cmd, base + ["{in}/motors.csv", "--esc-min-duty", "9", "--esc-max-duty", "6"])
    add(cmd, base + ["{in}/motors.csv", "--kf", "nan"])
    add(cmd, base + ["{in}/motors.csv", "--frobnicate"])

    # noise
    cmd, base = "noise", ["noise"]
    for name in ("nope.csv", "adir", "empty.csv", "garbage.csv", "garbage.bin", "nonutf8.csv", "noise_trunc.csv",
                 "noise_1e308.csv", "noise_nan.csv", "garbage.npz", "empty.npz", "trunc.npz"):
        add(cmd, base + [f"{{in}}/{name}", "--yaml", "{tmp}/imu.yaml"])
    add(cmd, base + ["{in}/noise.csv", "--yaml", "{tmp}/imu.yaml"], pre=["imu.yaml"], id="noise --yaml existing")
    add(cmd, base + ["{in}/noise.csv", "--plot", "{tmp}/a.png"], pre=["a.png"], id="noise --plot existing")
    add(cmd, base + ["{in}/noise.csv", "--plot", "{tmp}/nodir/a.png"])
    add(cmd, base + ["{in}/noise.csv", "--plot", "{tmp}/a.xyz"])
    for v in BAD_NUMBERS:
        add(cmd, base + ["{in}/noise.csv", "--rate", v])
    add(cmd, base + ["{in}/noise.csv", "--points", "0"])
    add(cmd, base + ["{in}/noise.csv", "--confidence", "nan"])
    add(cmd, base + ["{in}/noise.csv", "--columns", "a,b"])
    add(cmd, base + ["{in}/noise.csv", "--frobnicate"])

    # params
    cmd, base = "params", ["params"]
    for name in ("nope.json", "adir", "empty.json", "garbage.json", "nonutf8.json", "gyro_trunc.json",
                 "gyro_nan.json", "gyro_inf.json", "gyro_1e308.json", "motors.csv"):
        add(cmd, base + [f"{{in}}/{name}", "--out", "{tmp}/p.json"])
    good = ["{in}/gyro.json", "--out", "{tmp}/p.json"]
    add(cmd, base + good, pre=["p.json"], id="params --out existing")
    add(cmd, base + ["{in}/gyro.json", "--out", "{tmp}/nodir/p.json"])
    add(cmd, base + ["{in}/gyro.json", "--out", "{in}/afile/p.json"])
    add(cmd, base + ["{in}/gyro.json", "{in}/motors_nan.json", "--out", "{tmp}/p.json"])
    add(cmd, base + good + ["--acc", "{in}/acc_nan.json"])
    add(cmd, base + good + ["--latency", "{in}/latency_nan.json"])
    for v in ("nan", "inf", "-1", "0", "abc"):
        add(cmd, base + good + ["--latency", "{in}/latency.json", "--estimator-rate", v])
    add(cmd, base + good + ["--scenario", "{in}/nope.toml"])
    add(cmd, base + ["{in}/gyro.json"])
    add(cmd, base + good + ["--frobnicate"])

    # bench: only what fails before any work
    for bench in ("core", "sim", "attitude", "attitude-budget", "calib", "link", "control"):
        data = ["--data", "{in}/adir"] if bench.startswith("attitude") else []
        base = ["bench", bench, *data]
        add(f"bench {bench}", base + ["--json", "{tmp}/b.json"], pre=["b.json"], id=f"bench {bench} --json existing")
        add(f"bench {bench}", base + ["--json", "{tmp}/nodir/b.json"])
        add(f"bench {bench}", base + ["--json", "{in}/afile/b.json"])
        add(f"bench {bench}", base + ["--frobnicate"])
    for v in ("0", "-1", "nan", "abc", "1e308"):
        add("bench core", ["bench", "core", "--angles", v])
    add("bench core", ["bench", "core", "--repeats", "0"])
    add("bench core", ["bench", "core", "--arm-build", "{in}/nope"])
    for v in ("0", "nan", "inf", "-1"):
        add("bench sim", ["bench", "sim", "--duration", v])
    add("bench attitude", ["bench", "attitude", "--data", "{in}/nope"])
    add("bench attitude", ["bench", "attitude", "--data", "{in}/adir"])
    add("bench attitude", ["bench", "attitude", "--data", "{in}/afile"])
    add("bench attitude", ["bench", "attitude", "--data", "{in}/adir", "--plot", "{tmp}/a.png"], pre=["a.png"],
        id="bench attitude --plot existing")
    add("bench attitude", ["bench", "attitude", "--data", "{in}/adir", "--plot", "{tmp}/a.xyz"])
    add("bench attitude", ["bench", "attitude"])
    add("bench attitude-budget", ["bench", "attitude-budget", "--data", "{in}/nope"])
    add("bench calib", ["bench", "calib", "--seeds", "0"])
    add("bench calib", ["bench", "calib", "--protocol", "magic"])
    add("bench link", ["bench", "link", "--steps", "0"])
    add("bench link", ["bench", "link", "--steps", "nan"])

    # gcs
    for url in ("udp:", "udp:127.0.0.1", "udp:127.0.0.1:99999", "tcp:host:99999", "serial:/nonexistent",
                "serial:/nonexistent:57600", "serial:/dev/null:12345", "nonsense", ""):
        add("gcs", ["gcs", url])
    add("gcs", GCS + ["--tlog", "{tmp}/s.tlog"], pre=["s.tlog"], id="gcs --tlog existing")
    add("gcs", GCS + ["--tlog", "{tmp}/nodir/s.tlog"])
    add("gcs", GCS + ["--tlog", "{in}/afile/s.tlog"])
    add("gcs", GCS + ["--tlog", "{in}/adir"])
    for v in ("0", "nan", "inf", "-1", "abc"):
        add("gcs", GCS + ["--timeout", v])
    add("gcs", GCS + ["--tries", "0"])
    add("gcs", GCS + ["--signing-key", "{in}/nope.key"])
    add("gcs", GCS + ["--signing-key", "{in}/key_garbage.txt"])
    add("gcs", GCS + ["--frobnicate"])
    add("gcs", GCS + ["fly"])
    add("gcs arm", ["gcs", "serial:/nonexistent:57600", "arm"])
    add("gcs arm", GCS + ["arm", "now"])
    add("gcs disarm", ["gcs", "udp:", "disarm"])
    add("gcs disarm", GCS + ["disarm", "--frobnicate"])
    add("gcs kill", ["gcs", "tcp:host:99999", "kill"])
    add("gcs kill", GCS + ["--tlog", "{tmp}/s.tlog", "kill"], pre=["s.tlog"], id="gcs kill --tlog existing")
    for argv in (["0", "6", "2"], ["5", "6", "2"], ["1", "11", "2"], ["1", "nan", "2"], ["1", "6", "inf"],
                 ["1", "6", "0"], ["x", "6", "2"], ["1", "6"]):
        add("gcs motor-test", GCS + ["motor-test", *argv])
    add("gcs param", GCS + ["param"])
    add("gcs param get", GCS + ["param", "get"])
    add("gcs param get", ["gcs", "udp:", "param", "get", "FS_LINK_TIMEOUT"])
    for v in ("nan", "inf", "1e39", "abc"):
        add("gcs param set", GCS + ["param", "set", "FS_LINK_TIMEOUT", v])
    for name in ("nope.json", "adir", "empty.json", "garbage.json", "nonutf8.json", "params_trunc.json",
                 "params_nan.json"):
        add("gcs param load", GCS + ["param", "load", f"{{in}}/{name}"])

    # xbee setup
    radio = ["--pan", "3332", "--addr", "1", "--dest", "2", "--baud", "57600"]
    cmd, base = "xbee setup", ["xbee", "setup"]
    add(cmd, base + ["/nonexistent/tty"] + radio)
    add(cmd, base + ["{in}/adir"] + radio)
    add(cmd, base + ["/dev/ttyUSB9", "--pan", "zz", "--addr", "1", "--dest", "2", "--baud", "57600"])
    add(cmd, base + ["/dev/ttyUSB9", "--pan", "10000", "--addr", "1", "--dest", "2", "--baud", "57600"])
    add(cmd, base + ["/dev/ttyUSB9", "--pan", "3332", "--addr", "1", "--dest", "2", "--baud", "12345"])
    add(cmd, base + ["/dev/ttyUSB9", "--pan", "3332", "--addr", "1", "--dest", "2"])
    add(cmd, base + ["/dev/ttyUSB9"] + radio + ["--guard-time", "0"])
    add(cmd, base + ["/dev/ttyUSB9"] + radio + ["--timeout", "nan"])
    add(cmd, base + ["/dev/ttyUSB9"] + radio + ["--frobnicate"])
    add("xbee", ["xbee"])

    # log plot
    cmd, base = "log plot", ["log", "plot"]
    for name in ("nope.tlog", "adir", "empty.tlog", "garbage.tlog", "nonutf8.csv", "tlog_trunc.tlog"):
        add(cmd, base + [f"{{in}}/{name}", "--out", "{tmp}/plots"])
    add(cmd, base + ["{in}/garbage.tlog", "--out", "{tmp}/plots"], pre=["plots/esc.png"], id="log plot --out existing")
    add(cmd, base + ["{in}/garbage.tlog"], pre=["out/log/garbage/attitude.png"], id="log plot default out existing")
    add(cmd, base + ["{in}/garbage.tlog", "--out", "{in}/afile/plots"])
    add(cmd, base + ["{in}/garbage.tlog", "--frobnicate"])
    add("log", ["log"])

    # the top level
    add("", [])
    add("", ["frobnicate"])
    add("", ["--frobnicate"])
    return out


ROWS = rows()


# -------------------------------------------------------------------------------------------
# The checks


def _commands(parser: argparse.ArgumentParser, prefix=()) -> set[str]:
    """Every command path the parser knows: "paper", "calibrate gyro", "gcs param set" ..."""
    found = set()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                path = (*prefix, name)
                found.add(" ".join(path))
                found |= _commands(sub, path)
    return found


def _leaves(parser) -> set[str]:
    """The commands that run something (a group such as "calibrate" needs one of its subcommands)."""
    paths = _commands(parser)
    return {p for p in paths if not any(q.startswith(p + " ") for q in paths) or p in ("gcs",)}


def test_every_subcommand_has_rows():
    covered = {cmd for cmd, *_ in (r.values for r in ROWS)}
    missing = _leaves(build_parser()) - covered
    assert not missing, f"subcommands without bad-input rows in this table: {sorted(missing)}"


def _snapshot(*folders: Path) -> dict:
    return {p: (p.read_bytes(), p.stat().st_mtime_ns) for d in folders for p in sorted(d.rglob("*"))
            if p.is_file() or p.is_symlink()}


def _expand(argv, inputs: Path, tmp: Path) -> list[str]:
    return [a.replace("{in}", str(inputs)).replace("{tmp}", str(tmp)) for a in argv]


@pytest.mark.parametrize("cmd, argv, pre", ROWS)
def test_bad_input_is_one_line_and_exit_2(cmd, argv, pre, inputs, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for rel in pre:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_bytes(b"keep me\n")
    before = _snapshot(tmp_path, inputs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            code = main(_expand(argv, inputs, tmp_path))
        except BaseException as exc:  # noqa: BLE001 - anything escaping main is a traceback for the user
            pytest.fail(f"main raised {exc.__class__.__name__}: {exc}")
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    # In a terminal these print as lines of stderr; here pytest would only collect them.
    numeric = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    assert not numeric, f"numpy warnings reached the user: {numeric}"
    assert code == 2, f"exit {code}; stderr: {err!r}"
    assert len(err.splitlines()) == 1 and err.strip(), f"stderr should be one line, got {err!r}"
    assert _snapshot(tmp_path, inputs) == before, "a file was changed"


def test_the_installed_command_reports_bad_input_the_same_way(tmp_path):
    """Through the real entry point (python -m quetzal.cli), not only main()."""
    run = subprocess.run([sys.executable, "-m", "quetzal.cli", "calibrate", "gyro", str(tmp_path / "nope.csv")],
                         capture_output=True, text=True, cwd=tmp_path, timeout=60)
    assert run.returncode == 2 and len(run.stderr.splitlines()) == 1 and "Traceback" not in run.stderr
