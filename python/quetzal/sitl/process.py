"""The SITL main loop: the engine paced to the wall clock (or X times faster), bytes moved between
it and a transport, STATUSTEXT echoed to the console, clean shutdown on SIGINT/SIGTERM.

Each pass of the loop advances the engine by a bounded amount of work (MAX_STEPS_PER_PASS), so a
signal, whose handler runs between passes, stops the SITL at once however fine the plant step or
fast the asked-for speed; and a SITL that cannot keep up gives up the time it lags by beyond
MAX_LAG_S instead of chasing it in ever longer catch-up calls.
"""

from __future__ import annotations

import math
import select
import signal
import sys
import time

__all__ = ["serve"]

MAX_WAIT_S = 0.01  # the loop wakes at least this often to send what the firmware wrote
# Firmware ticks and plant RK4 steps one pass may run: some milliseconds of work.
MAX_STEPS_PER_PASS = 20_000
# Simulated time, in wall seconds at the asked-for speed, that a SITL behind the clock may still
# catch up; beyond it the pacing restarts from now (summary: slipped_s).
MAX_LAG_S = 0.25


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
    pass_s = max_pass_s(engine)
    start = wall_origin = time.monotonic()
    sim_start = sim_origin = engine.time_s
    slipped_s = 0.0
    try:
        while stop["signal"] is None:
            now = time.monotonic()
            target = sim_origin + (now - wall_origin) * speed
            lag_s = target - engine.time_s
            if lag_s > max(MAX_LAG_S * speed, pass_s):  # behind: drop what cannot be caught up
                slipped_s += lag_s / speed
                wall_origin, sim_origin = now, engine.time_s
                target = engine.time_s
            target = min(target, engine.time_s + pass_s)
            if duration_s is not None:
                target = min(target, duration_s)
            tx = engine.advance(target, transport.receive())
            transport.send(tx)
            if echo is not None and tx:
                for line in echo(tx):
                    print(f"[{engine.time_s:9.3f} s] {line}", file=out, flush=True)
            if duration_s is not None and engine.time_s > duration_s:
                break
            due_wall = wall_origin + (engine.time_s - sim_origin) / speed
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
            "realtime_factor": sim / wall if wall > 0 else float("inf"), "slipped_s": slipped_s}


def max_pass_s(engine) -> float:
    """Simulated seconds one pass may advance: MAX_STEPS_PER_PASS over the work of a tick (the
    firmware tick and the plant's ceil(period / plant step) RK4 steps), at least one tick."""
    dt = engine.dt_s
    plant_step = getattr(getattr(engine, "scenario", None), "plant_step_s", None) or dt
    per_tick = 1 + math.ceil(dt / plant_step - 1e-9)
    return max(1, MAX_STEPS_PER_PASS // per_tick) * dt
