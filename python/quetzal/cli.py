"""The ``quetzal`` command.

Each subcommand is one ``_add_<name>(subparsers)`` function that registers
its parser and sets ``run`` to a function taking the parsed arguments and
returning an exit code, or a module with a ``register(subparsers)`` of its own
(``_registered``); adding a subcommand means listing one of them in
``_COMMANDS``. Heavy modules (numpy, matplotlib, the
compiled core) are imported inside the ``run`` functions so ``--help`` is
instant and works before the core is built.

Exit codes: 0 success, 1 the work failed, 2 bad input (one line on stderr).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
from pathlib import Path

import quetzal


class UsageError(Exception):
    """Bad input: reported as one line on stderr with exit code 2."""

    def __init__(self, message: str, prog: str = "quetzal"):
        super().__init__(message)
        self.prog = prog


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse would print the usage block too; one line is enough
        raise UsageError(f"{message} (see {self.prog} --help)", self.prog)


# ---------------------------------------------------------------------------------------------
# Output helpers shared by subcommands.


def text_table(headers: list[str], rows: list[list], indent: str = "  ") -> str:
    """Plain aligned columns: text left-aligned, numbers right-aligned."""
    cells = [[str(c) for c in r] for r in rows]
    widths = [max(len(h), *(len(r[i]) for r in cells)) if cells else len(h) for i, h in enumerate(headers)]
    numeric = [all(_is_number(r[i]) for r in cells) and bool(cells) for i in range(len(headers))]

    def line(values):
        parts = [v.rjust(w) if num else v.ljust(w) for v, w, num in zip(values, widths, numeric)]
        return (indent + "  ".join(parts)).rstrip()

    return "\n".join([line(headers), line(["-" * w for w in widths])] + [line(r) for r in cells])


def _is_number(text: str) -> bool:
    try:
        float(text.rstrip("%x"))
        return True
    except ValueError:
        return text in ("-", "")


def jsonable(obj, digits: int = 7):
    """Dataclasses, numpy arrays and floats as plain JSON values (floats to ``digits`` significant digits)."""
    import numpy as np

    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: jsonable(getattr(obj, f.name), digits) for f in dataclasses.fields(obj)}
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist(), digits)
    if isinstance(obj, dict):
        return {str(k): jsonable(v, digits) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v, digits) for v in obj]
    if isinstance(obj, (np.integer, int)) and not isinstance(obj, bool):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        value = float(obj)
        return float(f"{value:.{digits}g}") if math.isfinite(value) else None
    return obj


def _output_dir(text: str) -> Path:
    path = Path(text)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot use {text!r} as the output directory: {exc.strerror or exc}") from None
    return path


def check_outputs(*targets, force: bool, prog: str = "quetzal") -> None:
    """Output files a command will write: each (None: not asked for) must be new, or --force given,
    and its folder must exist; UsageError (one line) otherwise, before any work is done."""
    for target in targets:
        if not target:
            continue
        path = Path(target)
        if path.exists() and not force:
            raise UsageError(f"{target} exists (use --force to overwrite it)", prog)
        if not path.resolve().parent.is_dir():
            raise UsageError(f"cannot write {str(target)!r}: its folder does not exist", prog)


def _finite(kind: str, low: float, high: float):
    """An argparse type: a float in [low, high]."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not (math.isfinite(value) and low <= value <= high):
            raise argparse.ArgumentTypeError(f"{kind} must be in [{low:g}, {high:g}], got {text}")
        return value

    return parse


def _count(low: int, high: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be in [{low}, {high}], got {text}")
        return value

    return parse


# ---------------------------------------------------------------------------------------------
# quetzal paper


def _add_paper(sub) -> None:
    p = sub.add_parser(
        "paper", help="recompute the seed paper's printed numbers and rerun its verification experiments",
        description="Recomputes the gyro calibration constants (1.13)-(1.15), Table 2 and the hover "
                    "rotor speed, classifying each printed number as reproduced, rounding or erratum, "
                    "and reruns the two rotating-table experiments of section V.1 (Figs 11 and 12) on "
                    "synthetic gyro data through the C core's ADC conversion and RK4 integrator. "
                    "Writes fig10.png, fig11.png, fig12.png and paper.json to --out.")
    p.add_argument("--json", action="store_true", help="print one JSON document instead of the tables")
    p.add_argument("--out", metavar="DIR", default="out/paper",
                   help="directory for the figures and a JSON copy (default: %(default)s)")
    p.add_argument("--no-figures", action="store_true", help="write nothing, only print")
    p.add_argument("--ramp-rate", metavar="DEG_S", type=_finite("the ramp rate", 0.1, 20.0), default=2.0,
                   help="table rate of the Fig. 12 run, deg/s (default: %(default)s, phi ramps to 76 deg)")
    p.add_argument("--noise", metavar="DEG_S", type=_finite("the noise", 0.0, 20.0), default=None,
                   help="white noise on the synthetic gyro readings, deg/s 1-sigma (default: 0.8)")
    p.add_argument("--seed", type=_count(0, 2**32 - 1), default=None,
                   help="seed of the synthetic noise (default: 2011)")
    p.set_defaults(run=_run_paper)


def _run_paper(args) -> int:
    from quetzal import paper

    out = None if args.no_figures else _output_dir(args.out)
    overrides = {k: v for k, v in (("noise_deg_s", args.noise), ("seed", args.seed)) if v is not None}
    report = paper.reproduce(paper.SensorModel(**overrides), ramp_rate_deg_s=args.ramp_rate)
    doc = jsonable(report)
    written = []
    if out is not None:
        from quetzal import plots

        figures = {"fig10.png": plots.fig10_calibration(report.sweep), "fig11.png": plots.fig11_rate(report.fig11),
                   "fig12.png": plots.fig12_angle(report.fig12)}
        try:
            for name, fig in figures.items():
                fig.savefig(out / name, dpi=110)
                written.append(str(out / name))
            (out / "paper.json").write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
            written.append(str(out / "paper.json"))
        except OSError as exc:
            raise UsageError(f"cannot write to {str(out)!r}: {exc.strerror or exc}") from None
    if args.json:
        print(json.dumps(doc, indent=1))
    else:
        print(_paper_text(report))
        if written:
            print("\nwrote " + ", ".join(written))
    return 0


def _paper_text(r) -> str:
    """The paper report as aligned plain-text tables."""
    out = ["Quetzal: the seed paper's numbers, recomputed",
           "status: reproduces = equal to the printed digits; erratum = does not follow from its inputs;",
           "        rounding = off by at most 0.1 % of the result (for calibration constants: of the",
           "        corrected rate at the 50 deg/s full scale)", "",
           "Gyro calibration: fit (1.10)-(1.12) -> normalised gain 1/m and offset b of (1.13)-(1.15)"]
    out.append(text_table(
        ["axis", "m", "b", "gain 1/m", "printed", "status", "implies m", "offset b", "printed", "status"],
        [[c.axis, f"{c.m:g}", f"{c.b:+.3f}", f"{c.gain.recomputed:.4f}", c.gain.printed_text, c.gain.status,
          f"{c.printed_gain_implies_m:.4f}", f"{c.offset.recomputed:+.4f}", c.offset.printed_text, c.offset.status]
         for c in r.calibration]))
    out += ["", "Table 2: rpm = Kv * Vrms (Kv = 1050 rpm/V, erratum 4), deg/s = 6 * rpm"]
    out.append(text_table(
        ["duty", "motor", "PWM %", "Vrms mV", "rpm", "printed", "diff", "deg/s", "printed", "diff", "status"],
        [[t.group, t.motor, f"{t.pwm_pct:.2f}", f"{t.vrms_v * 1000:.0f}", f"{t.rpm.recomputed:.2f}",
          t.rpm.printed_text, _signed(t.rpm.difference, 2), f"{t.deg_s.recomputed:.1f}", t.deg_s.printed_text,
          _signed(t.deg_s.difference, 1), _worst(t.rpm.status, t.deg_s.status)] for t in r.table2]))
    h = r.hover
    out += ["", "Hover (1.16)-(1.17) next to Table 2 (erratum 4)",
            text_table(["quantity", "value"], [
                ["mass", f"{h.mass_kg * 1000:.0f} g"], ["thrust per rotor m g / 4", f"{h.thrust_per_rotor_n:.3f} N"],
                ["kF (airframe estimate)", f"{h.kf_n_s2:.3g} N s^2/rad^2"],
                ["hover rotor speed", f"{h.hover_rad_s:.1f} rad/s = {h.hover_rpm:.0f} rpm"],
                ["Table 2 rpm", f"{h.table2_rpm_min:.1f} - {h.table2_rpm_max:.1f} rpm"],
                ["hover / fastest Table 2 entry", f"{h.hover_over_table2_max:.2f}x"],
                ["no-load Kv * battery", f"{h.no_load_rpm:.0f} rpm at {h.battery_v:.1f} V"]])]
    m = r.model
    out += ["", f"Verification (section V.1) on synthetic data: reading = m rate + b + N(0, {m.noise_deg_s:g}^2) "
            f"deg/s, 10-bit ADC every {m.sample_s:g} s, seed {m.seed}; C qz_gyro_convert + paper RK4 (h = 0.1 s)",
            "Calibration sweep (Fig. 10), error at 50 deg/s in deg/s"]
    out.append(text_table(["axis", "refit m", "refit b", "uncalibrated", "fit (1.10)-(1.12)", "printed (1.13)-(1.15)"],
                          [[s.axis, f"{s.fit_m:.4f}", f"{s.fit_b:+.3f}", f"{s.full_scale_error_uncalibrated:+.2f}",
                            f"{s.full_scale_error_calibrated:+.2f}", f"{s.full_scale_error_printed:+.2f}"]
                           for s in r.sweep]))
    f11 = r.fig11
    out += ["", f"Fig. 11: table at {f11.rate_deg_s:g} deg/s about {f11.axis} until {f11.stop_s:g} s, then stopped "
            f"(omega_{f11.axis}, deg/s)"]
    out.append(text_table(["plateau", "commanded", "measured mean", "error", "std", "uncalibrated error"],
                          [[p.label, f"{p.commanded_deg_s:.1f}", f"{p.mean_deg_s:.2f}", f"{p.mean_error_deg_s:+.2f}",
                            f"{p.std_deg_s:.2f}", f"{p.uncalibrated_mean_error_deg_s:+.2f}"] for p in f11.plateaus]))
    f12 = r.fig12
    out += ["", f"Fig. 12: {f12.rate_deg_s:g} deg/s about {f12.axis} until {f12.stop_s:g} s, then held "
            f"({f12.angle}, deg; expected {f12.expected_at_stop_deg:.1f} at the stop)"]
    out.append(text_table([f"{f12.angle} from", "at stop", "error", "ramp slope deg/s", "drift while held"],
                          [[t.label, f"{t.at_stop_deg:.1f}", f"{t.at_stop_deg - f12.expected_at_stop_deg:+.1f}",
                            f"{t.ramp_slope_deg_s:.3f}", f"{t.hold_drift_deg:+.1f}"] for t in f12.traces]))
    out.append(f"  random walk expected from the per-sample noise: {f12.random_walk_1sigma_deg:.1f} deg (1 sigma) "
               "at the stop")
    return "\n".join(out)


def _signed(value: float, decimals: int) -> str:
    # Rounded first so that a float32 residue such as -1e-5 prints as +0.00, not -0.00.
    return f"{round(value, decimals) + 0.0:+.{decimals}f}"


def _worst(*statuses: str) -> str:
    order = ("reproduces", "rounding", "erratum")
    return max(statuses, key=order.index)


# ---------------------------------------------------------------------------------------------
# quetzal sim


def _add_sim(sub) -> None:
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
    p.set_defaults(run=_run_sim)


def _scenario_path(text: str) -> Path:
    """A file as given, or a bare name looked up in ./scenarios and then in the repository's scenarios/."""
    path = Path(text)
    if path.exists() or path.suffix or os.sep in text:
        return path
    for folder in (Path("scenarios"), Path(__file__).resolve().parents[2] / "scenarios"):
        if (folder / f"{text}.toml").is_file():
            return folder / f"{text}.toml"
    return path


def _run_sim(args) -> int:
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


# ---------------------------------------------------------------------------------------------
# quetzal bench ...


def _add_bench(sub) -> None:
    p = sub.add_parser("bench", help="benchmarks against peers on the same data",
                       description="Side-by-side benchmarks; each prints a table and can write JSON.")
    benches = p.add_subparsers(dest="bench", metavar="BENCH", required=True, parser_class=_Parser)
    _add_bench_core(benches)
    _add_bench_sim(benches)
    _add_bench_attitude(benches)
    _add_bench_calib(benches)
    _add_bench_link(benches)
    _add_bench_control(benches)


def _report(result, format_result, json_arg: str | None) -> None:
    """A bench's output: its table (format_result(result, text_table)), or its JSON on stdout with
    ``--json -``; ``--json FILE`` also writes the JSON."""
    doc = jsonable(result)
    if json_arg == "-":
        print(json.dumps(doc, indent=1))
        return
    print(format_result(result, text_table))
    if json_arg:
        try:
            Path(json_arg).write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
        except OSError as exc:
            raise UsageError(f"cannot write {json_arg!r}: {exc.strerror or exc}") from None
        print(f"\nwrote {json_arg}")


def _add_bench_core(sub) -> None:
    p = sub.add_parser(
        "core", help="the C core's kinematics and RK4 against scipy and plain Python; ARM code size",
        description="Times quetzal.kinematics (dcm, euler_to_quat, quat_to_euler) against "
                    "scipy.spatial.transform.Rotation on the same random angles, and the paper's RK4 "
                    "integrator (quetzal.attitude, method 'paper') against a plain Python RK4 of (1.9) on "
                    "the same gyro log. Best of --repeats runs, time.perf_counter. With --arm-build, also "
                    "reports the core's Cortex-M4 code size from arm-none-eabi-size.")
    p.add_argument("--arm-build", metavar="DIR", help="an ARM build directory holding libquetzal_core.a")
    p.add_argument("--json", metavar="FILE", help="also write the results as JSON to FILE ('-' for stdout only)")
    p.add_argument("--angles", type=_count(10, 10_000_000), default=100_000, help="angle sets (default: %(default)s)")
    p.add_argument("--samples", type=_count(10, 10_000_000), default=20_000,
                   help="gyro samples for the RK4 (default: %(default)s)")
    p.add_argument("--repeats", type=_count(1, 100), default=5, help="repeats, best kept (default: %(default)s)")
    p.set_defaults(run=_run_bench_core)


def _run_bench_core(args) -> int:
    from quetzal.bench import core

    arm_lib = None
    if args.arm_build is not None:
        try:
            arm_lib = core.find_arm_library(Path(args.arm_build))
        except FileNotFoundError as exc:
            raise UsageError(str(exc)) from None
    result = core.run(n_angles=args.angles, n_samples=args.samples, repeats=args.repeats, arm_library=arm_lib)
    _report(result, core.format_result, args.json)
    return 0


def _add_bench_sim(sub) -> None:
    p = sub.add_parser(
        "sim", help="the lockstep simulator's loop speed against RotorPy; a dynamics cross-check",
        description="Times one qs_run of a tethered hover (1 ms plant step + IMU sample + firmware tick at "
                    "1 kHz per loop step; best of --repeats, time.perf_counter) against RotorPy's "
                    "Multirotor.step at 1 ms on the same airframe, and feeds one rotor-speed sequence to "
                    "both plants (drag and motor lag off) to report their position and attitude "
                    "divergence. Without rotorpy installed, its parts are skipped with a one-line note.")
    p.add_argument("--json", metavar="FILE", help="also write the results as JSON to FILE ('-' for stdout only)")
    p.add_argument("--duration", metavar="S", type=_finite("the duration", 0.01, 3600.0), default=60.0,
                   help="simulated seconds of the timed qs_run (default: %(default)s, 60,000 loop steps)")
    p.add_argument("--repeats", type=_count(1, 100), default=9, help="repeats, best kept (default: %(default)s)")
    p.add_argument("--peer-seconds", metavar="S", type=_finite("the RotorPy time", 0.05, 600.0), default=3.0,
                   help="wall time to spend stepping RotorPy (default: %(default)s)")
    p.add_argument("--check-duration", metavar="S", type=_finite("the cross-check duration", 0.01, 60.0),
                   default=5.0, help="simulated seconds of the cross-check (default: %(default)s)")
    p.set_defaults(run=_run_bench_sim)


def _run_bench_sim(args) -> int:
    from quetzal.bench import sim

    result = sim.run(duration_s=args.duration, repeats=args.repeats, peer_seconds=args.peer_seconds,
                     check_duration_s=args.check_duration)
    _report(result, sim.format_result, args.json)
    # Our own loop failing is a failure; a peer that cannot run is only a note.
    if result.quetzal is None:
        print(f"quetzal: error: {result.notes[0]}", file=sys.stderr)
        return 1
    return 0


def _add_bench_attitude(sub) -> None:
    p = sub.add_parser(
        "attitude", help="Quetzal's attitude estimator against VQF, Fusion and the paper's method on BROAD",
        description="Runs every BROAD trial (.mat) in --data through Quetzal's estimator (defaults, and "
                    "with latency_s set to the delay measured against the trial's optical reference), "
                    "VQF 6D, Fusion (imufusion) and the paper's gyro-only integrator at the data rate and "
                    "at 10 Hz, and reports per trial and on average: inclination RMSE, heading RMSE after "
                    "removing a constant offset, heading drift over the motion phase, and ns per sample "
                    "of each batch call (best of --repeats, time.perf_counter), next to the targets of "
                    "issue 3. Without vqf or imufusion installed their rows are skipped with a note. "
                    "Data: BROAD, Laidig et al., Data 6(7):72, 2021, CC BY 4.0.")
    p.add_argument("--data", metavar="DIR", required=True, help="folder of BROAD .mat trials")
    p.add_argument("--json", metavar="FILE", help="also write the results as JSON to FILE ('-' for stdout only)")
    p.add_argument("--plot", metavar="FILE", help="write a PNG of the errors and costs to FILE")
    p.add_argument("--repeats", type=_count(1, 100), default=3, help="repeats, best kept (default: %(default)s)")
    p.set_defaults(run=_run_bench_attitude)


def _check_writable(text: str | None) -> None:
    # Fail before a minute of work, not after it.
    if text and text != "-" and not Path(text).resolve().parent.is_dir():
        raise UsageError(f"cannot write {text!r}: its folder does not exist")


def _run_bench_attitude(args) -> int:
    from quetzal.bench import attitude, attitude_report, broad

    _check_writable(args.json)
    _check_writable(args.plot)
    try:
        trials = [broad.load_trial(f) for f in broad.find_trials(args.data)]
    except broad.BroadError as exc:
        raise UsageError(str(exc)) from None
    result = attitude.run(trials, repeats=args.repeats, data=args.data,
                          progress=lambda text: print(f"quetzal bench attitude: {text}", file=sys.stderr))
    doc = jsonable(result)
    if args.json == "-":
        print(json.dumps(doc, indent=1))
    else:
        print(attitude_report.format_result(result, text_table))
    try:
        if args.json and args.json != "-":
            Path(args.json).write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
            print(f"\nwrote {args.json}")
        if args.plot:
            attitude_report.figure(result).savefig(args.plot, dpi=100)
            print(f"wrote {args.plot}", file=sys.stderr if args.json == "-" else sys.stdout)
    except OSError as exc:
        raise UsageError(f"cannot write output: {exc.strerror or exc}") from None
    # Our own estimator failing is a failure; a peer that cannot run is only a note.
    if any(t.methods["quetzal"] is None for t in result.trials):
        print("quetzal: error: Quetzal's estimator failed on a trial (see the notes)", file=sys.stderr)
        return 1
    return 0


def _add_bench_calib(sub) -> None:
    p = sub.add_parser(
        "calib", help="the gyro calibration's accuracy on simulated rate-table runs, next to imucal",
        description="Simulates --seeds x six rate-table runs (mounting x, -x, y, -y, z, -z; the --protocol's "
                    "plateaus for 30 s apiece; 10-bit ADC, default noise, 400 Hz) of a gyro with known scale, bias "
                    "and misalignment, fits Quetzal's full model and imucal's TurntableCalibration to the same "
                    "samples, and reports the calibrated output's scale (%%), bias (deg/s) and misalignment (mrad) "
                    "errors against issue 5's targets; once with the default noise, once without the bias "
                    "random walk. Without imucal installed its rows are skipped with a note.")
    p.add_argument("--json", metavar="FILE", help="also write the results as JSON to FILE ('-' for stdout only)")
    p.add_argument("--seeds", type=_count(1, 100), default=8, help="seeds per configuration (default: %(default)s)")
    p.add_argument("--protocol", choices=("recommended", "legacy"), default="recommended",
                   help="recommended: 0, +-150, +-300, +-600 deg/s with rest between (docs/calibration.md); legacy: "
                        "the paper-like 0, 20, 50, 100, 0 deg/s (default: %(default)s)")
    p.set_defaults(run=_run_bench_calib)


def _run_bench_calib(args) -> int:
    from quetzal.bench import calib
    from quetzal.calib import GyroCalibrationError

    _check_writable(args.json)
    try:
        result = calib.run(seeds=args.seeds, protocol=args.protocol)
    except GyroCalibrationError as exc:  # our own fit failing on the simulated runs is a failure
        print(f"quetzal: error: Quetzal's calibration failed: {exc}", file=sys.stderr)
        return 1
    _report(result, calib.format_result, args.json)
    return 0


# ---------------------------------------------------------------------------------------------

# quetzal calibrate ... / quetzal noise (the calibration lab: python/quetzal/calib/cli_*.py)


def _add_bench_link(sub) -> None:
    p = sub.add_parser(
        "link", help="the SITL ground link: command-to-ESC latency, telemetry throughput at 57600 baud",
        description="Runs the SITL in this process: a pymavlink ground station sends MANUAL_CONTROL steps over "
                    "loopback UDP and the wall time to the first firmware tick with the new ESC pulse is "
                    "measured (10 Hz and 1 kHz firmware); then the telemetry received over the XBee-like "
                    "serial link at 57600 baud, default rates and every stream at 50 Hz.")
    p.add_argument("--json", metavar="FILE", help="also write the results as JSON to FILE ('-' for stdout only)")
    p.add_argument("--steps", type=_count(3, 1000), default=20, help="throttle steps per rate (default: %(default)s)")

    def run(args) -> int:
        from quetzal.bench import link

        _report(link.run(steps=args.steps), link.format_result, args.json)
        return 0

    p.set_defaults(run=run)


def _add_bench_control(sub) -> None:
    p = sub.add_parser(
        "control", help="the closed loop in the lockstep simulator: steps, a torque impulse, tethered hover",
        description="STABILIZED at 1 kHz with the paper's calibrated gyros: 10 deg roll and pitch steps on the "
                    "gimbal stand, a 0.05 N*m torque impulse of 0.1 s, and hover on a tether, per ESC output "
                    "(50 Hz PWM, 400 Hz PWM, OneShot125), against issue 7's targets.")
    p.add_argument("--json", metavar="FILE", help="also write the results as JSON to FILE ('-' for stdout only)")

    def run(args) -> int:
        from quetzal.bench import control

        _report(control.run(), control.format_result, args.json)
        return 0

    p.set_defaults(run=run)


def _add_calibrate(sub) -> None:
    from quetzal.calib import cli_acc, cli_gyro, cli_motors

    p = sub.add_parser("calibrate", help="calibrate rate gyros (rate table), accelerometers (still positions) "
                                         "or motors and ESCs (thrust stand)",
                       description="The calibration lab: each subcommand fits a model to a log and writes JSON "
                                   "for the firmware (docs/calibration.md).")
    group = p.add_subparsers(dest="calibrate", metavar="WHAT", required=True, parser_class=_Parser)
    cli_gyro.register(group)
    cli_acc.register(group)
    cli_motors.register(group)


def _registered(module: str):
    """The adder of a command whose module registers itself (``register(subparsers)``), imported
    only when the parser is built."""

    def add(sub) -> None:
        import importlib

        importlib.import_module(module).register(sub)

    return add


_COMMANDS = (_add_paper, _add_sim, _registered("quetzal.sitl.cli_sitl"), _add_calibrate,
             _registered("quetzal.calib.cli_noise"), _registered("quetzal.calib.cli_params"), _add_bench,
             _registered("quetzal.gcs.cli_gcs"), _registered("quetzal.xbee.cli_xbee"),
             _registered("quetzal.log.cli_log"))


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="quetzal",
        description="Quetzal: an open software stack for home-built quadrotors. "
                    "Run `quetzal COMMAND --help` for a command's options.",
        epilog="Exit codes: 0 success, 1 failure, 2 bad input.")
    parser.add_argument("--version", action="version", version=f"quetzal {quetzal.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=_Parser)
    for add in _COMMANDS:
        add(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Runs the command line ``argv`` (default: sys.argv[1:]) and returns the exit code."""
    try:
        args = build_parser().parse_args(argv)
        return int(args.run(args) or 0)
    except UsageError as exc:
        print(f"{exc.prog}: error: {exc}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help and --version exit through argparse
        return exc.code if isinstance(exc.code, int) else 0
    except (ImportError, ValueError, RuntimeError) as exc:
        print(f"quetzal: error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:
        # The reader (e.g. `| head`) went away: not an error worth a traceback.
        sys.stdout = open(os.devnull, "w")
        return 0
    except KeyboardInterrupt:
        print("quetzal: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
