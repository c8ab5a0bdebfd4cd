"""``quetzal bench link``: the ground link in the SITL — command-to-ESC latency and telemetry throughput.

* latency: a pymavlink ground station (a thread) sends MANUAL_CONTROL throttle steps over loopback
  UDP to the SITL loop (this process's main thread, the same ``serve`` as ``quetzal sitl``); the
  time from the send to the first firmware tick whose ESC pulse reflects the step is measured on
  the wall clock, for the paper's 10 Hz firmware rate and a 1 kHz one. The path: UDP, the
  transport, the pacing loop, the tick schedule and ``qz_node_step`` (parse, handle, vehicle tick).
* throughput: the SITL on its XBee-like pseudo-terminal at 57600 baud (8N1: 5760 bytes/s), a
  pymavlink reader on the terminal, the default telemetry rates and then every stream at its
  50 Hz maximum; bytes/s and messages/s received next to the link's capacity.
* failsafes: the firmware in the SITL engine, stepped tick by tick in simulated time (no wall
  clock, so the figures are exact), armed by pymavlink-encoded frames: the time from the last
  MANUAL_CONTROL of a stream to the first tick with every ESC at the stop pulse (FS_CMD_TIMEOUT),
  and from the last ground heartbeat to it when no stream was sent (FS_LINK_TIMEOUT).
Timings are for reading, never asserted.
"""

from __future__ import annotations

import json
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["run", "format_result", "LinkBench"]

BAUD = 57600
STREAMS = ("SR_SYS_STATUS", "SR_ATTITUDE", "SR_ATTITUDE_Q", "SR_SCALED_IMU", "SR_RAW_IMU", "SR_SERVO_OUT",
           "SR_BATTERY")


@dataclass(frozen=True)
class Latency:
    firmware_rate_hz: float
    samples: int
    median_ms: float
    p95_ms: float
    max_ms: float
    tick_period_ms: float


@dataclass(frozen=True)
class Throughput:
    config: str
    baud: int
    capacity_bytes_s: float
    bytes_s: float
    messages_s: float
    utilisation: float
    per_message_hz: dict


@dataclass(frozen=True)
class Failsafe:
    case: str                     # "pilot commands lost" or "no ground link"
    firmware_rate_hz: float
    timeout_s: float              # the parameter in force
    to_stop_s: float              # last frame -> first tick with every ESC at the stop pulse


@dataclass(frozen=True)
class LinkBench:
    latency: tuple
    throughput: tuple
    failsafes: tuple = ()


class _Watch:
    """Wraps the engine: notes the wall time at which the ESC pulse first changes after a send."""

    def __init__(self, engine):
        self.engine = engine
        self.sent_at = None
        self.pulse = None
        self.latencies = []

    def __getattr__(self, name):
        return getattr(self.engine, name)

    def advance(self, until_s, rx=b""):
        tx = self.engine.advance(until_s, rx)
        pulse = float(self.engine.sitl.last.vehicle.esc.pulse_us[0])
        if self.sent_at is not None and self.pulse is not None and pulse != self.pulse:
            self.latencies.append(time.monotonic() - self.sent_at)
            self.sent_at = None
        self.pulse = pulse
        return tx


def _engine(tmp: Path, params: dict):
    from quetzal.sitl import DEFAULT_SCENARIO
    from quetzal.sitl.engine import Engine
    from quetzal.sitl.params_file import QUICK_START

    path = tmp / "params.json"
    path.write_text(json.dumps({"params": {**QUICK_START, **params}}))
    return Engine(DEFAULT_SCENARIO, path)


def latency(rate_hz: float, steps: int = 20) -> Latency:
    from pymavlink import mavutil

    from quetzal.sitl.process import serve
    from quetzal.sitl.transport import UdpTransport

    with tempfile.TemporaryDirectory() as tmp:
        watch = _Watch(_engine(Path(tmp), {"IMU_RATE": rate_hz}))
        conn = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255)
        transport = UdpTransport(conn.port.getsockname())

        def ground():
            conn.wait_heartbeat(timeout=5)
            hb = lambda: conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, 0, 0, 0, 0)  # noqa: E731
            for _ in range(15):  # linked and still for 1.5 s: the arming checks can pass
                hb()
                time.sleep(0.1)
            conn.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
            for k in range(steps + 1):
                time.sleep(0.25 + 0.01 * (k % 7))  # not in step with the tick, so every phase is seen
                hb()
                watch.sent_at = time.monotonic()
                conn.mav.manual_control_send(1, 0, 0, 200 if k % 2 else 400, 0, 0)
            time.sleep(0.3)

        client = threading.Thread(target=ground, daemon=True)
        client.start()
        serve(watch, transport, duration_s=2.1 + (steps + 1) * 0.3 + 0.5, quiet=True)
        client.join(timeout=5)
        transport.close()
        conn.close()
    ms = np.array(watch.latencies[1:]) * 1e3  # the first step also waits for the arm to settle
    if len(ms) == 0:
        raise RuntimeError(f"bench link: no throttle step reached the ESC output at {rate_hz:g} Hz")
    return Latency(rate_hz, len(ms), float(np.median(ms)), float(np.percentile(ms, 95)), float(ms.max()),
                   1e3 / rate_hz)


def throughput(config: str, params: dict, seconds: float = 4.0) -> Throughput:
    from pymavlink import mavutil

    from quetzal.sitl.process import serve
    from quetzal.sitl.transport import PtyTransport

    with tempfile.TemporaryDirectory() as tmp:
        engine = _engine(Path(tmp), params)
        transport = PtyTransport(BAUD)
        counts, total = {}, [0]
        conn = mavutil.mavlink_connection(transport.name, baud=BAUD, source_system=255)

        def reader():
            conn.wait_heartbeat(timeout=5)
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                m = conn.recv_match(blocking=True, timeout=0.1)
                if m is not None and m.get_type() != "BAD_DATA":
                    counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
                    total[0] += len(m.get_msgbuf())

        client = threading.Thread(target=reader, daemon=True)
        client.start()
        serve(engine, transport, duration_s=seconds + 2.0, quiet=True)
        client.join(timeout=5)
        conn.close()
        transport.close()
    capacity = BAUD / 10.0
    return Throughput(config, BAUD, capacity, total[0] / seconds, sum(counts.values()) / seconds,
                      total[0] / seconds / capacity, {k: v / seconds for k, v in sorted(counts.items())})


def failsafe(rate_hz: float, stream: bool) -> Failsafe:
    """Arms on a 1 Hz ground heartbeat (and, with stream, a 20 Hz MANUAL_CONTROL stream for 0.5 s),
    then stops the stream (the heartbeat goes on) or everything; the simulated time to the stop."""
    from pymavlink.dialects.v20 import common

    mav = common.MAVLink(None, srcSystem=255, srcComponent=190)
    hb = lambda: mav.heartbeat_encode(common.MAV_TYPE_GCS, common.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(mav)  # noqa: E731
    with tempfile.TemporaryDirectory() as tmp:
        e = _engine(Path(tmp), {"IMU_RATE": rate_hz})
        dt = e.dt_s
        t = 0.0
        while t < 1.5:  # linked and still: the arming checks can pass
            e.advance(t, [hb()])
            t += 0.1
        stop = e.state()["esc_pulse_us"]  # disarmed: the stop pulse
        last = e.time_s  # rx goes to the first tick an advance runs: the frame's tick time
        e.advance(t, [hb(), mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav)])
        if stream:
            for _ in range(10):
                t += 0.05
                last = e.time_s
                e.advance(t, [mav.manual_control_encode(1, 0, 0, 300, 0, 0).pack(mav)])
        if not e.state()["armed"]:
            raise RuntimeError(f"bench link: the vehicle did not arm at {rate_hz:g} Hz")
        next_hb = t + 1.0
        while e.state()["armed"] or e.state()["esc_pulse_us"] != stop:
            t += dt
            rx = []
            if stream and t >= next_hb:  # the ground station stays; only the stream stopped
                rx, next_hb = [hb()], next_hb + 1.0
            e.advance(t, rx)
            if t - last > 30.0:
                raise RuntimeError("bench link: no failsafe 30 s after the ground went quiet")
        name = "FS_CMD_TIMEOUT" if stream else "FS_LINK_TIMEOUT"
        timeout = next(x.default for x in e.params.table if x.name == name)
        # the stop is applied in the tick at e.time_s - dt (advance runs ticks up to t)
        return Failsafe("pilot commands lost" if stream else "no ground link", rate_hz, timeout,
                        e.time_s - dt - last)


def run(rates=(10.0, 1000.0), steps: int = 20) -> LinkBench:
    lat = tuple(latency(r, steps) for r in rates)
    full = {name: 50.0 for name in STREAMS}
    full["IMU_RATE"] = 1000.0
    thr = (throughput("default rates, 10 Hz firmware", {}),
           throughput("every stream at 50 Hz, 1 kHz firmware", full))
    fs = tuple(failsafe(r, stream) for stream in (True, False) for r in rates)
    return LinkBench(lat, thr, fs)


def format_result(result: LinkBench, text_table) -> str:
    out = ["quetzal bench link: MANUAL_CONTROL over loopback UDP -> first firmware tick with the new ESC pulse",
           text_table(["firmware rate", "steps", "median ms", "p95 ms", "max ms", "tick period ms"],
                      [[f"{x.firmware_rate_hz:g} Hz", x.samples, f"{x.median_ms:.2f}", f"{x.p95_ms:.2f}",
                        f"{x.max_ms:.2f}", f"{x.tick_period_ms:g}"] for x in result.latency]),
           "", f"telemetry over the SITL's serial link at {BAUD} baud (8N1), read by pymavlink",
           text_table(["config", "capacity B/s", "received B/s", "messages/s", "use of link"],
                      [[x.config, f"{x.capacity_bytes_s:.0f}", f"{x.bytes_s:.0f}", f"{x.messages_s:.1f}",
                        f"{100 * x.utilisation:.0f} %"] for x in result.throughput])]
    for x in result.throughput:
        out.append(f"  {x.config}: " + ", ".join(f"{k} {v:.1f}/s" for k, v in x.per_message_hz.items()))
    if result.failsafes:
        out += ["", "link failsafes, in the firmware's own time: the last frame -> every ESC at the stop pulse "
                "(target: the timeout + one tick)",
                text_table(["failsafe", "firmware rate", "timeout s", "to stop s", "target s"],
                           [[x.case, f"{x.firmware_rate_hz:g} Hz", f"{x.timeout_s:g}", f"{x.to_stop_s:.3f}",
                             f"{x.timeout_s + 1.0 / x.firmware_rate_hz:.3f}"] for x in result.failsafes])]
    return "\n".join(out)
