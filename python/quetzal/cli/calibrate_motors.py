"""``quetzal calibrate motors BENCH.csv``: motor and ESC characterisation from bench data.

``register(subparsers)`` adds the ``motors`` command to the ``calibrate`` group; ``run(args)``
returns the exit code (0 done, 2 bad input with one line on stderr). numpy, scipy and
matplotlib are imported inside ``run`` so that ``--help`` stays instant.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from quetzal.clitypes import finite
from quetzal.numerics import quiet_numerics, require_finite
from quetzal.outputs import check_outputs, check_plot
from quetzal.report import jsonable, text_table

PROG = "quetzal calibrate motors"


def register(subparsers) -> argparse.ArgumentParser:
    """Adds ``motors`` to ``subparsers`` (the ``calibrate`` group's) and returns its parser."""
    p = subparsers.add_parser(
        "motors", help="motor and ESC characterisation from bench data (rpm, thrust, torque, step logs)",
        description="Characterises each motor and its ESC from a bench CSV (format: docs/calibration.md): "
                    "steady points `motor, duty_pct, rpm` with optional `thrust_n` (or thrust_g), `torque_nm`, "
                    "`voltage_v`, `current_a`, or a timed step log `t, motor, duty_pct, rpm`. Reports the "
                    "duty to start spinning, to lift and to hover the airframe, the saturation duty, "
                    "rpm-vs-duty and F = kF*w^2, Q = kM*w^2 fits, the thrust-curve factor as PX4 THR_MDL_FAC "
                    "and ArduPilot MOT_THST_EXPO, spin-up and spin-down time constants, the spread between "
                    "motors, and flags a usable maximum well below the ESC's nominal full duty (the paper's "
                    "7.6 %). A `vrms_v` column instead of rpm gives Table 2's derived columns (rpm = Kv*Vrms).",
        epilog="Exit codes: 0 success, 2 bad input (one line on stderr).")
    p.add_argument("bench", metavar="BENCH.csv", help="the bench CSV file")
    p.add_argument("--mass-kg", type=finite("the mass", 0.001, 1000.0), default=0.4,
                   help="airframe mass for the lift and hover duties, kg (default: %(default)s, Table 1)")
    p.add_argument("--esc-min-duty", type=finite("the ESC's minimum duty", 0.0, 100.0), default=5.0,
                   metavar="PCT", help="the ESC's nominal stop duty, %% (default: %(default)s)")
    p.add_argument("--esc-max-duty", type=finite("the ESC's maximum duty", 0.0, 100.0), default=10.0,
                   metavar="PCT", help="the ESC's nominal full-throttle duty, %% (default: %(default)s)")
    p.add_argument("--kf", type=finite("kF", 1e-12, 1.0), default=None, metavar="N_S2",
                   help="thrust coefficient kF, N/(rad/s)^2, for lift and hover when the bench has no thrust")
    p.add_argument("--kv", type=finite("Kv", 1.0, 100000.0), default=1050.0,
                   help="motor Kv, rpm/V, for a vrms_v column (default: %(default)s, Table 1)")
    p.add_argument("--spin-rpm", type=finite("the spin threshold", 0.0, 1e6), default=100.0, metavar="RPM",
                   help="a motor above this counts as spinning (default: %(default)s)")
    p.add_argument("--rpm-fit", choices=("auto", "linear", "quadratic"), default="auto",
                   help="rpm-vs-duty fit; auto keeps the quadratic term when an F-test says so (default)")
    p.add_argument("--out", metavar="FILE.json", help="write the result as JSON")
    p.add_argument("--plot", metavar="FILE.png", help="write a PNG of the fits and step responses")
    p.add_argument("--force", action="store_true", help="overwrite --out / --plot files that exist")
    p.add_argument("--json", action="store_true", help="print the JSON document instead of the tables")
    p.set_defaults(run=run, func=run)
    return p


class _Bad(Exception):
    pass


def run(args) -> int:
    """Runs the command for parsed ``args``; returns the exit code."""
    try:
        return _run(args)
    except _Bad as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2


def _run(args) -> int:
    from quetzal.calib import motors, motors_io

    check_outputs(args.out, args.plot, force=args.force, prog=PROG)
    check_plot(args.plot, PROG)
    if args.esc_min_duty >= args.esc_max_duty:
        raise _Bad(f"--esc-min-duty {args.esc_min_duty:g} must be below --esc-max-duty {args.esc_max_duty:g}")
    settings = motors.Settings(mass_kg=args.mass_kg, esc_min_duty_pct=args.esc_min_duty,
                               esc_max_duty_pct=args.esc_max_duty, spin_threshold_rpm=args.spin_rpm,
                               kf_n_s2=args.kf, rpm_fit=args.rpm_fit, kv_rpm_per_v=args.kv)
    try:
        series, derived = motors_io.read_bench(args.bench, args.kv)
        with quiet_numerics():
            report = motors.analyse(series, settings, derived)
    except motors.MotorDataError as exc:
        raise _Bad(str(exc)) from None
    _require_finite(report)
    for w in report.warnings:
        print(f"{PROG}: warning: {w}", file=sys.stderr)
    doc = {"input": str(args.bench), **jsonable(report)}
    text = json.dumps(doc, indent=1)
    print(text if args.json else format_report(report))
    written = []
    try:
        if args.out:
            Path(args.out).write_text(text + "\n", encoding="utf-8")
            written.append(args.out)
        if args.plot:
            motors_io.figure(report, series).savefig(args.plot, dpi=100)
            written.append(args.plot)
    except OSError as exc:
        raise _Bad(f"cannot write output: {exc.strerror or exc}") from None
    if written:
        print("wrote " + ", ".join(written), file=sys.stderr if args.json else sys.stdout)
    return 0


def _require_finite(report) -> None:
    """Every result the report has (None: the data did not allow it) must be a number: a NaN kF
    written to the JSON would flow on into quetzal params."""
    for m in report.motors:
        fields = {"kF": m.kf.k if m.kf else None, "kM": m.km.k if m.km else None,
                  "the rpm fit": m.rpm_fit.coeffs if m.rpm_fit else None,
                  "the thrust fit": m.thrust_fit.coeffs if m.thrust_fit else None,
                  "the thrust-curve factor": m.thrust_curve.factor if m.thrust_curve else None,
                  **{name: getattr(m, name) for name in (
                      "start_duty_pct", "saturation_duty_pct", "saturation_rpm", "max_usable_duty_pct",
                      "lift_duty_pct", "hover_duty_pct", "hover_throttle", "hover_rpm", "tau_up_s", "tau_down_s")}}
        require_finite(fields, f"motor {m.motor}", PROG)


def _f(value, fmt: str = ".2f", scale: float = 1.0) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value * scale:{fmt}}"


def _pm(value, se, fmt: str) -> str:
    if value is None:
        return "-"
    return f"{value:{fmt}} ± {se:.1g}" if math.isfinite(se) else f"{value:{fmt}}"


def format_report(r) -> str:
    """The report as plain tables (what ``run`` prints without --json)."""
    s = r.settings
    out = [f"Motor and ESC characterisation: {len(r.motors)} motor(s), "
           f"{'timed step log' if r.timed else 'steady points'}; airframe {s.mass_kg:g} kg, "
           f"ESC nominal {s.esc_min_duty_pct:g}..{s.esc_max_duty_pct:g} %", "",
           "Duty, % of the PWM period"]
    out.append(text_table(
        ["motor", "tested", "start", "lift", "hover", "hover u", "saturation", "usable max"],
        [[m.motor, f"{m.duty_tested_pct[0]:g}..{m.duty_tested_pct[1]:g}", _f(m.start_duty_pct), _f(m.lift_duty_pct),
          _f(m.hover_duty_pct), _f(m.hover_throttle, ".3f"), _f(m.saturation_duty_pct),
          _f(m.max_usable_duty_pct) + (" !" if m.max_duty_flag else "")] for m in r.motors]))
    out += ["", "Fits (rpm = c0 + c1 d + c2 d^2 on the usable range; F = kF w^2, Q = kM w^2, w in rad/s)"]
    out.append(text_table(
        ["motor", "rpm fit", "R^2", "rms rpm", "kF N/(rad/s)^2", "kM N*m/(rad/s)^2", "THR_MDL_FAC",
         "tau up ms", "tau down ms"],
        [[m.motor, ("quadratic" if len(m.rpm_fit.coeffs) == 3 else "linear") if m.rpm_fit else "-",
          _f(m.rpm_fit.r2 if m.rpm_fit else None, ".5f"), _f(m.rpm_fit.rms if m.rpm_fit else None, ".1f"),
          _pm(m.kf.k, m.kf.se, ".4g") if m.kf else "-", _pm(m.km.k, m.km.se, ".4g") if m.km else "-",
          _pm(m.thrust_curve.factor, m.thrust_curve.se, ".3f") if m.thrust_curve else "-",
          _f(m.tau_up_s, ".1f", 1e3), _f(m.tau_down_s, ".1f", 1e3)] for m in r.motors]))
    curves = [m for m in r.motors if m.thrust_curve]
    if curves:
        out += ["", "Thrust curve T/Tmax = (1-f) u + f u^2, u = (d - zero)/(full - zero): PX4 THR_MDL_FAC and "
                "ArduPilot MOT_THST_EXPO = f; MOT_SPIN_MIN/MAX place zero and full in the ESC's range"]
        out.append(text_table(
            ["motor", "zero %", "full %", "Tmax N", "THR_MDL_FAC", "MOT_THST_EXPO", "MOT_SPIN_MIN", "MOT_SPIN_MAX"],
            [[m.motor, _f(c.zero_duty_pct), _f(c.full_duty_pct), _f(c.thrust_max_n, ".3f"), _f(c.thr_mdl_fac, ".3f"),
              _f(c.mot_thst_expo, ".3f"), _f(c.mot_spin_min, ".3f"), _f(c.mot_spin_max, ".3f")]
             for m in curves for c in [m.thrust_curve]]))
    if r.spread:
        out += ["", "Spread between motors (max - min)"]
        out.append(text_table(["quantity", "unit", "min", "max", "spread", "% of mean", "motors (min, max)"],
                              [[q.quantity, q.unit, f"{q.minimum:.4g}", f"{q.maximum:.4g}", f"{q.spread:.3g}",
                                _f(q.spread_pct, ".1f"), f"{q.motor_min}, {q.motor_max}"] for q in r.spread]))
    if r.derived:
        out += ["", "Table 2's derived columns: rpm = Kv * Vrms, deg/s = 6 * rpm"]
        out.append(text_table(["motor", "duty %", "Vrms mV", "rpm", "deg/s"],
                              [[d.motor, f"{d.duty_pct:.2f}", f"{d.vrms_v * 1000:g}", f"{d.rpm:.1f}",
                                f"{d.deg_s:.1f}"] for d in r.derived]))
    for flag in r.flags:
        out.append(f"FLAG: {flag}")
    notes = [f"motor {m.motor}: {n}" for m in r.motors for n in m.notes if not n.startswith("motor ")]
    if notes:
        out += ["", "Notes:"] + [f"  {n}" for n in notes]
    return "\n".join(out)
