"""``quetzal bench ...``: side-by-side benchmarks, each printing a table and optionally writing JSON.

The benches' work lives in quetzal.bench; this module only wires their options and output.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from quetzal.clitypes import Parser, count, finite
from quetzal.errors import UsageError
from quetzal.outputs import check_outputs, check_plot
from quetzal.report import jsonable, text_table


def register(sub) -> None:
    """Adds ``bench`` and its benches to the top-level subparsers."""
    p = sub.add_parser("bench", help="benchmarks against peers on the same data",
                       description="Side-by-side benchmarks; each prints a table and can write JSON.")
    benches = p.add_subparsers(dest="bench", metavar="BENCH", required=True, parser_class=Parser)
    _add_bench_core(benches)
    _add_bench_sim(benches)
    _add_bench_attitude(benches)
    _add_bench_attitude_budget(benches)
    _add_bench_calib(benches)
    _add_bench_link(benches)
    _add_bench_control(benches)


def _bench_parser(sub, name: str, **texts):
    """One bench's parser, with the --json and --force options every bench has."""
    p = sub.add_parser(name, **texts)
    p.add_argument("--json", metavar="FILE", help="also write the results as JSON to FILE ('-' for stdout only)")
    p.add_argument("--force", action="store_true", help="replace --json (and --plot) if they exist")
    return p


def _checked(run):
    """``run`` after the checks of the files it will write (new or --force, in a folder that
    exists, a plot format matplotlib has): a bench takes minutes, its output must not fail after."""
    def checked(args) -> int:
        json_file = None if args.json == "-" else args.json
        plot = getattr(args, "plot", None)
        check_outputs(json_file, plot, force=args.force)
        check_plot(plot)
        return run(args)

    return checked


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
    p = _bench_parser(
        sub, "core", help="the C core's kinematics and RK4 against scipy and plain Python; ARM code size",
        description="Times quetzal.kinematics (dcm, euler_to_quat, quat_to_euler) against "
                    "scipy.spatial.transform.Rotation on the same random angles, and the paper's RK4 "
                    "integrator (quetzal.attitude, method 'paper') against a plain Python RK4 of (1.9) on "
                    "the same gyro log. Best of --repeats runs, time.perf_counter. With --arm-build, also "
                    "reports the core's Cortex-M4 code size from arm-none-eabi-size.")
    p.add_argument("--arm-build", metavar="DIR", help="an ARM build directory holding libquetzal_core.a")
    p.add_argument("--angles", type=count(10, 10_000_000), default=100_000, help="angle sets (default: %(default)s)")
    p.add_argument("--samples", type=count(10, 10_000_000), default=20_000,
                   help="gyro samples for the RK4 (default: %(default)s)")
    p.add_argument("--repeats", type=count(1, 100), default=5, help="repeats, best kept (default: %(default)s)")
    p.set_defaults(run=_checked(_run_bench_core))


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
    p = _bench_parser(
        sub, "sim", help="the lockstep simulator's loop speed against RotorPy; a dynamics cross-check",
        description="Times one qs_run of a tethered hover (1 ms plant step + IMU sample + firmware tick at "
                    "1 kHz per loop step; best of --repeats, time.perf_counter) against RotorPy's "
                    "Multirotor.step at 1 ms on the same airframe, and feeds one rotor-speed sequence to "
                    "both plants (drag and motor lag off) to report their position and attitude "
                    "divergence. Without rotorpy installed, its parts are skipped with a one-line note.")
    p.add_argument("--duration", metavar="S", type=finite("the duration", 0.01, 3600.0), default=60.0,
                   help="simulated seconds of the timed qs_run (default: %(default)s, 60,000 loop steps)")
    p.add_argument("--repeats", type=count(1, 100), default=9, help="repeats, best kept (default: %(default)s)")
    p.add_argument("--peer-seconds", metavar="S", type=finite("the RotorPy time", 0.05, 600.0), default=3.0,
                   help="wall time to spend stepping RotorPy (default: %(default)s)")
    p.add_argument("--check-duration", metavar="S", type=finite("the cross-check duration", 0.01, 60.0),
                   default=5.0, help="simulated seconds of the cross-check (default: %(default)s)")
    p.set_defaults(run=_checked(_run_bench_sim))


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
    p = _bench_parser(
        sub, "attitude", help="Quetzal's attitude estimator against VQF, Fusion and the paper's method on BROAD",
        description="Runs every BROAD trial (.mat) in --data through Quetzal's estimator (defaults, and "
                    "with latency_s set to the delay measured against the trial's optical reference), "
                    "VQF 6D, Fusion (imufusion) and the paper's gyro-only integrator at the data rate and "
                    "at 10 Hz, and reports per trial and on average: inclination RMSE, heading RMSE after "
                    "removing a constant offset, heading drift over the motion phase, and ns per sample "
                    "of each batch call (best of --repeats, time.perf_counter), next to the targets of "
                    "issue 3. Without vqf or imufusion installed their rows are skipped with a note. "
                    "Data: BROAD, Laidig et al., Data 6(7):72, 2021, CC BY 4.0.")
    p.add_argument("--data", metavar="DIR", required=True, help="folder of BROAD .mat trials")
    p.add_argument("--plot", metavar="FILE", help="write a PNG of the errors and costs to FILE")
    p.add_argument("--repeats", type=count(1, 100), default=3, help="repeats, best kept (default: %(default)s)")
    p.set_defaults(run=_checked(_run_bench_attitude))


def _run_bench_attitude(args) -> int:
    from quetzal.bench import attitude, attitude_report, broad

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


def _add_bench_attitude_budget(sub) -> None:
    p = _bench_parser(
        sub, "attitude-budget", help="what limits the attitude estimate on BROAD, measured against the reference",
        description="For every BROAD trial (.mat) in --data: the gyro's and the accelerometer's delays against "
                    "the optical reference, the gyro's scale and bias fitted to it, and Quetzal's inclination "
                    "RMSE with one error source at a time replaced by the reference's own values (the delay "
                    "compensated, the gyro calibrated, an ideal gyro at the IMU's time and at the reference's), "
                    "and the reference itself at the IMU's delay. None of these runs is an estimator one could "
                    "ship; together they bound what an IMU-only estimator can reach (docs/attitude-evaluation.md). "
                    "Data: BROAD, Laidig et al., Data 6(7):72, 2021, CC BY 4.0.")
    p.add_argument("--data", metavar="DIR", required=True, help="folder of BROAD .mat trials")
    p.set_defaults(run=_checked(_run_bench_attitude_budget))


def _run_bench_attitude_budget(args) -> int:
    from quetzal.bench import attitude_budget, broad

    try:
        trials = [broad.load_trial(f) for f in broad.find_trials(args.data)]
        result = attitude_budget.run(
            trials, data=args.data,
            progress=lambda name: print(f"quetzal bench attitude-budget: {name}", file=sys.stderr))
    except broad.BroadError as exc:
        raise UsageError(str(exc)) from None
    _report(result, attitude_budget.format_result, args.json)
    return 0


def _add_bench_calib(sub) -> None:
    p = _bench_parser(
        sub, "calib", help="the gyro calibration's accuracy on simulated rate-table runs, next to imucal",
        description="Simulates --seeds x six rate-table runs (mounting x, -x, y, -y, z, -z; the --protocol's "
                    "plateaus for 30 s apiece; 10-bit ADC, default noise, 400 Hz) of a gyro with known scale, bias "
                    "and misalignment, fits Quetzal's full model and imucal's TurntableCalibration to the same "
                    "samples, and reports the calibrated output's scale (%%), bias (deg/s) and misalignment (mrad) "
                    "errors against issue 5's targets; once with the default noise, once without the bias "
                    "random walk. Without imucal installed its rows are skipped with a note.")
    p.add_argument("--seeds", type=count(1, 100), default=8, help="seeds per configuration (default: %(default)s)")
    p.add_argument("--protocol", choices=("recommended", "legacy"), default="recommended",
                   help="recommended: 0, +-150, +-300, +-600 deg/s with rest between (docs/calibration.md); legacy: "
                        "the paper-like 0, 20, 50, 100, 0 deg/s (default: %(default)s)")
    p.set_defaults(run=_checked(_run_bench_calib))


def _run_bench_calib(args) -> int:
    from quetzal.bench import calib
    from quetzal.calib import GyroCalibrationError

    try:
        result = calib.run(seeds=args.seeds, protocol=args.protocol)
    except GyroCalibrationError as exc:  # our own fit failing on the simulated runs is a failure
        print(f"quetzal: error: Quetzal's calibration failed: {exc}", file=sys.stderr)
        return 1
    _report(result, calib.format_result, args.json)
    return 0


def _add_bench_link(sub) -> None:
    p = _bench_parser(
        sub, "link", help="the SITL ground link: command-to-ESC latency, telemetry throughput at 57600 baud",
        description="Runs the SITL in this process: a pymavlink ground station sends MANUAL_CONTROL steps over "
                    "loopback UDP and the wall time to the first firmware tick with the new ESC pulse is "
                    "measured (10 Hz and 1 kHz firmware); then the telemetry received over the XBee-like "
                    "serial link at 57600 baud, default rates and every stream at 50 Hz.")
    p.add_argument("--steps", type=count(3, 1000), default=20, help="throttle steps per rate (default: %(default)s)")

    def run(args) -> int:
        from quetzal.bench import link

        _report(link.run(steps=args.steps), link.format_result, args.json)
        return 0

    p.set_defaults(run=_checked(run))


def _add_bench_control(sub) -> None:
    p = _bench_parser(
        sub, "control", help="the closed loop in the lockstep simulator: steps, a torque impulse, tethered hover",
        description="STABILIZED at 1 kHz with the paper's calibrated gyros: 10 deg roll and pitch steps on the "
                    "gimbal stand, a 0.05 N*m torque impulse of 0.1 s, and hover on a tether, per ESC output "
                    "(50 Hz PWM, 400 Hz PWM, OneShot125): uncalibrated, after the six-position accelerometer "
                    "calibration and after the board-level calibration; then hover as a small pack drains, "
                    "with and without BAT_V_REF sag compensation; against issue 7's targets.")

    def run(args) -> int:
        from quetzal.bench import control

        _report(control.run(), control.format_result, args.json)
        return 0

    p.set_defaults(run=_checked(run))
