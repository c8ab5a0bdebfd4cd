"""``quetzal sim``: one scenario on the virtual test stand, the firmware in the loop."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import signal
import sys
from pathlib import Path

from quetzal.clitypes import count, finite
from quetzal.errors import UsageError
from quetzal.outputs import output_dir
from quetzal.report import jsonable

# The checkout (three folders above this file): its scenarios/ also resolve a bare name.
_REPOSITORY = Path(__file__).resolve().parents[3]


def register(sub) -> None:
    """Adds ``sim`` to the top-level subparsers."""
    p = sub.add_parser(
        "sim", help="run a scenario on the virtual test stand, firmware in the loop",
        description="Runs a scenario file (TOML, docs/scenarios.md) in lockstep: the plant "
                    "(quadrotor, battery, ESCs, mount), the IMU's sensor chain and the real firmware tick. "
                    "Writes log.npz and PNG plots to --out and prints a summary. SCENARIO is a file, or "
                    "the name of one in the repository's scenarios/ folder (e.g. paper-rate-table). "
                    "A run whose estimated memory or step count is above the limits is refused before it "
                    "starts; SIGINT or SIGTERM stops a run at once (exit 130 or 143) and writes nothing.")
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file, or a name from scenarios/")
    p.add_argument("--out", metavar="DIR", help="directory for log.npz and the plots (default: out/sim/NAME)")
    p.add_argument("--json", action="store_true", help="print one JSON document instead of the summary")
    p.add_argument("--no-plots", action="store_true", help="write only log.npz")
    p.add_argument("--force", action="store_true",
                   help="replace a log.npz or plots already in the output directory (without it they are kept "
                        "and the run is refused)")
    p.add_argument("--max-memory", metavar="GIB", type=finite("the memory limit", 1e-9, 1e6), default=None,
                   help="refuse a run whose log (and plots) would need more than GIB GiB of memory (default: "
                        "$QUETZAL_SIM_MAX_MEMORY_GIB, else 4)")
    p.add_argument("--max-steps", metavar="N", type=finite("the step limit", 1.0, 1e18), default=None,
                   help="refuse a run of more than N firmware ticks and plant steps (default: "
                        "$QUETZAL_SIM_MAX_STEPS, else 1e10)")
    p.add_argument("--seed", type=count(0, 2**64 - 1), default=None, help="override the scenario's seed")
    p.add_argument("--params", metavar="PARAMS.json",
                   help="lay a `quetzal params` file's firmware.gyro/esc/acc tables over the scenario's [firmware]")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="assignments",
                   help="change one scenario value (after --params; repeatable): KEY a dotted path as error "
                        "messages name keys (mount.table_axis_body, script[3].t_s), VALUE a TOML value or a bare "
                        "word, e.g. --set mount.table_axis_body=y --set scenario.duration_s=10")
    p.set_defaults(run=run)


def _scenario_path(text: str) -> Path:
    """A file as given, or a bare name looked up in ./scenarios and then in the repository's scenarios/."""
    path = Path(text)
    if path.exists() or path.suffix or os.sep in text:
        return path
    for folder in (Path("scenarios"), _REPOSITORY / "scenarios"):
        if (folder / f"{text}.toml").is_file():
            return folder / f"{text}.toml"
    return path


def run(args) -> int:
    from quetzal import sim
    from quetzal.sim.overrides import load_scenario_for_run

    try:
        scenario = load_scenario_for_run(_scenario_path(args.scenario), args.params, tuple(args.assignments))
        if args.seed is not None:
            scenario = dataclasses.replace(scenario, seed=args.seed)
        limits = sim.Limits.from_environment()
    except sim.ScenarioError as exc:
        raise UsageError(str(exc)) from None
    if args.max_memory is not None:
        limits = limits.with_memory(args.max_memory, "--max-memory")
    if args.max_steps is not None:
        limits = limits.with_steps(args.max_steps, "--max-steps")
    out = Path(args.out) if args.out else _default_out(scenario.name)
    from quetzal.sim import plots

    names = ["log.npz", *(() if args.no_plots else plots.file_names(scenario.mount.kind))]
    targets = [_inside(out, name) for name in names]
    in_the_way = [p.name for p in targets if p.exists()]
    if in_the_way and not args.force:
        raise UsageError(f"{out} already holds {', '.join(in_the_way)} (use --force to replace "
                         f"{'them' if len(in_the_way) > 1 else 'it'})")
    with _signals_stop_the_run() as stopped:
        try:
            try:
                log = sim.run(scenario, limits, plots=not args.no_plots)
            except sim.ScenarioError as exc:
                raise UsageError(str(exc)) from None
            _write(log, out, targets, stopped)
        except (KeyboardInterrupt, _Stopped):
            name = stopped.get("signal", "SIGINT")
            print(f"quetzal sim: stopped by {name}; nothing written to {out}", file=sys.stderr)
            return 128 + signal.Signals[name].value
    if "signal" in stopped:  # it came while the files were being renamed into place
        print(f"quetzal sim: stopped by {stopped['signal']} after writing {out}", file=sys.stderr)
        return 128 + signal.Signals[stopped["signal"]].value
    summary = sim.summarize(log)
    if args.json:
        print(json.dumps({"summary": jsonable(summary), "files": [str(p) for p in targets]}, indent=1))
    else:
        print(_sim_text(summary, scenario.description))
        print("\nwrote " + ", ".join(str(p) for p in targets))
    return 0


class _Stopped(Exception):
    """Raised by the SIGTERM handler, between two pieces of the run or two files."""


@contextlib.contextmanager
def _signals_stop_the_run():
    """SIGINT raises KeyboardInterrupt and SIGTERM _Stopped in the main thread, which the run sees
    between two C calls; the dict says which signal came. Once ``committing`` is set in it (the
    files are being renamed into place) a signal is only noted, so the outputs are all old or all
    new. The exit code is then 128 + the signal's number (130, 143), as a shell reports it."""
    stopped: dict = {}

    def on_signal(signum, _frame):
        stopped["signal"] = signal.Signals(signum).name
        if not stopped.get("committing"):
            raise KeyboardInterrupt if signum == signal.SIGINT else _Stopped()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stopped
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _default_out(name: str) -> Path:
    """out/sim/NAME; the parser has checked NAME is one plain token, and this checks it again."""
    base = Path("out") / "sim"
    out = base / name
    if out.resolve().parent != base.resolve():
        raise UsageError(f"scenario name {name!r} would put the outputs outside {base}")
    return out


def _inside(out: Path, name: str) -> Path:
    """out/NAME, refused unless it is a file directly in out (the names are ours, but say so)."""
    path = out / name
    if path.resolve().parent != out.resolve():
        raise UsageError(f"refusing to write {str(path)!r}: outside the output directory {str(out)!r}")
    return path


def _write(log, out: Path, targets: list, stopped: dict) -> None:
    """The plots (the slow part) and log.npz, each to a temporary file in out, then all renamed
    into place: an interruption before the renames leaves the old files and no new one."""
    from quetzal.sim.log import temp_beside

    output_dir(str(out))
    temps = []
    try:
        figures = {}
        if len(targets) > 1:
            from quetzal.sim import plots

            figures = plots.figures(log)
        for path in targets:
            temps.append((temp_beside(path), path))
            if path.name == "log.npz":
                log.save(temps[-1][0])
            else:
                figures[path.name].savefig(temps[-1][0], dpi=100, format="png")
        stopped["committing"] = True
        for temp, path in temps:
            os.replace(temp, path)
    except OSError as exc:
        raise UsageError(f"cannot write to {str(out)!r}: {exc.strerror or exc}") from None
    finally:
        for temp, _ in temps:
            temp.unlink(missing_ok=True)


def _sim_text(s, description: str) -> str:
    rows = [["mount", s.mount], ["simulated", f"{s.duration_s:.2f} s ({s.rows} log rows)"],
            ["wall time", f"{s.wall_s * 1000:.1f} ms ({s.realtime_factor:,.0f}x real time)"],
            ["attitude error, final / max", f"{s.final_attitude_error_deg:.2f} / {s.max_attitude_error_deg:.2f} deg"],
            ["battery", f"min {s.vbat_min_v:.2f} V, max {s.ibat_max_a:.1f} A, final charge {s.soc_final:.1%}"],
            ["fastest rotor", f"{s.motor_rpm_max:,.0f} rpm"], ["armed", f"{s.time_armed_s:.1f} s"],
            ["firmware flags", ", ".join(s.flags) or "none"]]
    if s.mount in ("free", "tether"):
        rows.insert(5, ["highest", f"{s.height_max_m:.2f} m above the ground (centre of mass)"])
    head = f"Quetzal sim: {s.scenario}" + (f" - {description}" if description else "")
    width = max(len(k) for k, _ in rows)
    return "\n".join([head] + [f"  {k.ljust(width)}  {v}" for k, v in rows])
