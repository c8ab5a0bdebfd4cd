"""MAVProxy, unmodified and headless, against `quetzal sitl`: it connects, reads the parameters, arms.

MAVProxy is a third-party ground station; `make test` installs it into .venv (the Makefile's
mavproxy stamp). It runs `--non-interactive` with its startup commands in `--cmd`, which it runs
before it has heard the vehicle, so the arm is repeated (`repeat add 1 arm throttle`) until the
link is up. Everything else is at MAVProxy's defaults, its 1 Hz heartbeat included, which the old
0.5 s link failsafe tripped within half a second of every arm (users needed `set heartbeat 5`);
the vehicle must now stay armed on it. Its output lines are what it shows a user.
"""

import os
import select
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sitl_client import QUETZAL, free_udp_port

MAVPROXY = Path(sys.executable).with_name("mavproxy.py")


@pytest.mark.skipif(not MAVPROXY.exists() and shutil.which("mavproxy.py") is None,
                    reason="MAVProxy is not installed (make test installs it)")
def test_mavproxy_reads_the_parameters_and_arms(tmp_path):
    from quetzal.core import lib

    port = free_udp_port()
    sitl = subprocess.Popen([*QUETZAL, "sitl", "--gcs", f"udp:127.0.0.1:{port}", "--params",
                             str(tmp_path / "p.json")], cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    exe = str(MAVPROXY) if MAVPROXY.exists() else shutil.which("mavproxy.py")
    proxy = subprocess.Popen([sys.executable, exe, f"--master=udpin:127.0.0.1:{port}", "--non-interactive",
                              "--state-basedir", str(tmp_path), "--logfile", str(tmp_path / "mav.tlog"),
                              "--cmd", "repeat add 1 arm throttle"],
                             cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1,
                             env={**os.environ, "PYTHONUNBUFFERED": "1"})
    seen, lines = set(), []
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and not {"params", "armed"} <= seen:
            if not select.select([proxy.stdout], [], [], 1.0)[0]:
                continue
            line = proxy.stdout.readline()
            if not line:
                break
            lines.append(line.rstrip())
            if f"Received {lib.qz_params_count()} parameters" in line:
                seen.add("params")
            if line.strip().startswith("ARMED"):
                seen.add("armed")
        if "armed" in seen:
            time.sleep(4.0)  # armed on MAVProxy's 1 Hz heartbeat for longer than any failsafe time
    finally:
        for p in (proxy, sitl):
            p.terminate()
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
    assert {"params", "armed"} <= seen, "MAVProxy said:\n" + "\n".join(lines[-40:])
    vehicle = sitl.stdout.read()  # the vehicle's STATUSTEXTs, as the SITL echoes them
    assert "Armed" in vehicle
    assert "Failsafe" not in vehicle, vehicle[-2000:]
