"""The SITL main loop: the engine paced to the wall clock (or X times faster), bytes moved between
it and a transport, STATUSTEXT echoed to the console, clean shutdown on SIGINT/SIGTERM."""

from __future__ import annotations

import select
import signal
import sys
import time

__all__ = ["serve"]

MAX_WAIT_S = 0.01  # the loop wakes at least this often to send what the firmware wrote


def _statustext_echo():
    """A parser of the firmware's own output that yields its STATUSTEXT lines (pymavlink decodes)."""
    from pymavlink.dialects.v20 import common

    mav = common.MAVLink(None)
    mav.robust_parsing = True

    def lines(data: bytes):
        try:
            msgs = mav.parse_buffer(data) or []
        except Exception:  # a decoding problem must never stop the vehicle
            return []
        return [m.text for m in msgs if m.get_type() == "STATUSTEXT"]

    return lines


def serve(engine, transport, speed: float = 1.0, duration_s: float | None = None, quiet: bool = False,
          out=sys.stdout) -> dict:
    """Runs until SIGINT/SIGTERM (or duration_s of simulated time). Returns a summary."""
    stop = {"signal": None}

    def on_signal(signum, _frame):
        stop["signal"] = signal.Signals(signum).name

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    echo = None if quiet else _statustext_echo()
    start = time.monotonic()
    sim_start = engine.time_s
    try:
        while stop["signal"] is None:
            now = time.monotonic()
            target = sim_start + (now - start) * speed
            if duration_s is not None:
                target = min(target, duration_s)
            tx = engine.advance(target, transport.receive())
            transport.send(tx)
            if echo is not None and tx:
                for line in echo(tx):
                    print(f"[{engine.time_s:9.3f} s] {line}", file=out, flush=True)
            if duration_s is not None and engine.time_s > duration_s:
                break
            due_wall = start + (engine.time_s - sim_start) / speed
            wait = min(max(due_wall - time.monotonic(), 0.0), MAX_WAIT_S)
            if wait > 0.0:
                try:
                    select.select([transport], [], [], wait)
                except InterruptedError:
                    pass
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    wall = time.monotonic() - start
    sim = engine.time_s - sim_start
    return {"stopped_by": stop["signal"] or "duration", "sim_s": sim, "wall_s": wall,
            "realtime_factor": sim / wall if wall > 0 else float("inf")}
