"""``quetzal bench sim``: the lockstep loop's speed, and the plant's dynamics against RotorPy.

Three parts, each run on its own so that one failing (RotorPy missing, say)
leaves the others' figures standing:

* speed: one ``qs_run`` of a tethered hover, a loop step being a 1 ms plant
  step + an IMU sample + a firmware tick at 1 kHz; best of ``repeats``;
* peer speed: RotorPy's ``Multirotor.step`` at 1 ms on the same airframe in
  hover, constant rotor-speed command, its default integrator;
* cross-check: one rotor-speed sequence into both plants (drag off, rotor
  speeds held over each step so neither motor model acts), and the position
  and attitude divergence after it.

Frames (docs/benchmarks.md): RotorPy's world and body have z up and scalar-last
quaternions. F = diag(1, -1, -1) takes NED to NWU and FRD to FLU; it is a half
turn about x, so RotorPy's quaternion is ours with y and z negated, stored
[x, y, z, w]. Timings are for reading, never asserted.

The parts live in sim_frames.py (frames, geometry, divergence), sim_plant.py (our plant and
runner) and sim_rotorpy.py (RotorPy); their names are also here.
"""

from __future__ import annotations

import platform
from dataclasses import dataclass

import numpy as np

from quetzal.bench.sim_frames import (
    FLIP,
    GRAVITY,
    attitude_angle,
    divergence,
    quat_from_rotorpy,
    quat_to_rotorpy,
    rotor_positions_frd,
    rotor_sequence,
    rotorpy_params,
)
from quetzal.bench.sim_plant import (
    MOTOR_LAG_OFF_S,
    LoopSpeed,
    _run_once,  # noqa: F401  (the tests time one run of the hover)
    hover_scenario,
    hover_throttle,
    loop_speed,
    quetzal_trajectory,
)
from quetzal.bench.sim_rotorpy import CrossCheck, PeerSpeed, cross_check, rotorpy_speed

__all__ = ["FLIP", "GRAVITY", "MOTOR_LAG_OFF_S", "TARGET_STEPS_PER_S", "LoopSpeed", "PeerSpeed", "CrossCheck",
           "SimBench", "quat_to_rotorpy", "quat_from_rotorpy", "rotor_positions_frd", "rotorpy_params",
           "rotor_sequence", "attitude_angle", "divergence", "hover_scenario", "hover_throttle", "loop_speed",
           "quetzal_trajectory", "rotorpy_speed", "cross_check", "machine", "run", "format_result"]

TARGET_STEPS_PER_S = 2_000_000


@dataclass(frozen=True)
class SimBench:
    machine: str
    versions: str
    repeats: int
    target_steps_per_s: int
    quetzal: LoopSpeed | None
    rotorpy: PeerSpeed | None
    ratio: float | None             # quetzal steps/s over RotorPy's
    crosscheck: CrossCheck | None
    notes: tuple[str, ...]          # one line per part that could not run


def machine() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            model = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), "")
    except OSError:
        model = ""
    return f"{model or platform.processor() or platform.machine()}, {platform.system()} {platform.release()}"


def _versions() -> str:
    from importlib import metadata

    try:
        peer = f"rotorpy {metadata.version('rotorpy')}"
    except metadata.PackageNotFoundError:
        peer = "rotorpy not installed"
    return f"python {platform.python_version()}, numpy {np.__version__}, {peer}"


def _attempt(label, notes, fn, *args):
    try:
        return fn(*args)
    except Exception as exc:  # one part failing, whatever the cause, must not hide the others
        text = str(exc).strip().splitlines()
        notes.append(f"{label} failed: {type(exc).__name__}: {text[0] if text else ''}")
    return None


def run(duration_s: float = 60.0, repeats: int = 3, peer_seconds: float = 3.0,
        check_duration_s: float = 5.0) -> SimBench:
    notes: list[str] = []
    ours = _attempt("quetzal loop", notes, loop_speed, duration_s, repeats)
    peer = check = None
    try:
        import rotorpy.vehicles.multirotor  # noqa: F401
    except ImportError as exc:
        notes.append(f"rotorpy is not importable ({exc}): its speed and the cross-check are skipped "
                     "(pip install rotorpy)")
    else:
        peer = _attempt("rotorpy speed", notes, rotorpy_speed, peer_seconds)
        check = _attempt("cross-check", notes, cross_check, check_duration_s)
    ratio = ours.steps_per_s / peer.steps_per_s if ours and peer else None
    return SimBench(machine(), _versions(), repeats, TARGET_STEPS_PER_S, ours, peer, ratio, check, tuple(notes))


def format_result(r: SimBench, text_table) -> str:
    """Aligned plain-text tables of a :class:`SimBench`."""
    out = [f"quetzal bench sim on {r.machine}", f"  {r.versions}", "",
           "Loop speed, one core (a step: 1 ms of plant, one IMU sample, one firmware tick at 1 kHz)"]
    rows = []
    if r.quetzal:
        q = r.quetzal
        out.append(f"  quetzal: {q.mount} hover, throttle {q.throttle:.3f}, thrust/weight {q.thrust_over_weight:.3f}, "
                   f"{q.height_m:.2f} m up, tilt <= {q.max_tilt_deg:.1f} deg")
        met = "met" if q.steps_per_s >= r.target_steps_per_s else "NOT met"
        rows.append([f"quetzal qs_run, best of {r.repeats}", q.steps, f"{q.best_s:.4f}", f"{q.steps_per_s:.0f}",
                     f"{q.realtime_factor:.0f}x", f">= {r.target_steps_per_s} ({met})"])
    if r.rotorpy:
        p = r.rotorpy
        rows.append([f"rotorpy Multirotor.step, {p.integrator}", p.steps, f"{p.seconds:.4f}", f"{p.steps_per_s:.0f}",
                     f"{p.realtime_factor:.2f}x", "-"])
    if rows:
        out.append(text_table(["model", "steps", "seconds", "steps/s", "real time", "target"], rows))
    if r.ratio is not None:
        out.append(f"  quetzal / rotorpy: {r.ratio:.0f}x the steps per second")
    if r.crosscheck:
        c = r.crosscheck
        out += ["", f"Dynamics cross-check: the same rotor speeds for {c.duration_s:g} s in {c.step_s * 1e3:g} ms "
                f"steps, drag and motor lag off; rotorpy by {c.rotorpy_integrator}",
                text_table(["quantity", "at the end", "largest"], [
                    ["position divergence, m", f"{c.position_divergence_m:.2e}", f"{c.max_position_divergence_m:.2e}"],
                    ["attitude divergence, deg", f"{c.attitude_divergence_deg:.2e}",
                     f"{c.max_attitude_divergence_deg:.2e}"],
                    ["vehicle travel, m", f"{c.travel_m:.2f}", "-"],
                    ["vehicle rotation from the start, deg", "-", f"{c.max_rotation_deg:.1f}"]])]
    out += [""] * bool(r.notes) + [f"  note: {n}" for n in r.notes]
    return "\n".join(out)
