"""``quetzal sim``: one scenario on the virtual test stand, the firmware in the loop."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

from quetzal.cli.common import UsageError, _count, _output_dir, jsonable

# The checkout (three folders above this file): its scenarios/ also resolve a bare name.
_REPOSITORY = Path(__file__).resolve().parents[3]


def register(sub) -> None:
    """Adds ``sim`` to the top-level subparsers."""
    p = sub.add_parser(
        "sim", help="run a scenario on the virtual test stand, firmware in the loop",
        description="Runs a scenario file (TOML, docs/scenarios.md) in one lockstep C call: the plant "
                    "(quadrotor, battery, ESCs, mount), the IMU's sensor chain and the real firmware tick. "
                    "Writes log.npz and PNG plots to --out and prints a summary. SCENARIO is a file, or "
                    "the name of one in the repository's scenarios/ folder (e.g. paper-rate-table).")
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file, or a name from scenarios/")
    p.add_argument("--out", metavar="DIR", help="directory for log.npz and the plots (default: out/sim/NAME)")
    p.add_argument("--json", action="store_true", help="print one JSON document instead of the summary")
    p.add_argument("--no-plots", action="store_true", help="write only log.npz")
    p.add_argument("--seed", type=_count(0, 2**64 - 1), default=None, help="override the scenario's seed")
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
        log = sim.run(scenario)
    except sim.ScenarioError as exc:
        raise UsageError(str(exc)) from None
    out = _output_dir(args.out or str(Path("out") / "sim" / scenario.name))
    written = [out / "log.npz"]
    try:
        log.save(written[0])
        if not args.no_plots:
            from quetzal.sim import plots

            for name, fig in plots.figures(log).items():
                fig.savefig(out / name, dpi=100)
                written.append(out / name)
    except OSError as exc:
        raise UsageError(f"cannot write to {str(out)!r}: {exc.strerror or exc}") from None
    summary = sim.summarize(log)
    if args.json:
        print(json.dumps({"summary": jsonable(summary), "files": [str(p) for p in written]}, indent=1))
    else:
        print(_sim_text(summary, scenario.description))
        print("\nwrote " + ", ".join(str(p) for p in written))
    return 0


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
