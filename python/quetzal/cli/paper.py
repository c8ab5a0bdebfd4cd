"""``quetzal paper``: the seed paper's printed numbers recomputed, and its verification experiments rerun."""

from __future__ import annotations

import json

from quetzal.clitypes import count, finite
from quetzal.errors import UsageError
from quetzal.outputs import make_dir, planned_dir
from quetzal.report import jsonable, text_table


def register(sub) -> None:
    """Adds ``paper`` to the top-level subparsers."""
    p = sub.add_parser(
        "paper", help="recompute the seed paper's printed numbers and rerun its verification experiments",
        description="Recomputes the gyro calibration constants (1.13)-(1.15), Table 2 and the hover "
                    "rotor speed, classifying each printed number as reproduced, rounding or erratum, "
                    "and reruns the two rotating-table experiments of section V.1 (Figs 11 and 12) on "
                    "synthetic gyro data through the C core's ADC conversion and RK4 integrator. "
                    "Writes fig10.png, fig11.png, fig12.png and paper.json to --out (new files, or --force).")
    p.add_argument("--json", action="store_true", help="print one JSON document instead of the tables")
    p.add_argument("--out", metavar="DIR", default="out/paper",
                   help="directory for the figures and a JSON copy (default: %(default)s)")
    p.add_argument("--no-figures", action="store_true", help="write nothing, only print")
    p.add_argument("--force", action="store_true", help="replace the figures and paper.json if --out has them")
    p.add_argument("--ramp-rate", metavar="DEG_S", type=finite("the ramp rate", 0.1, 20.0), default=2.0,
                   help="table rate of the Fig. 12 run, deg/s (default: %(default)s, phi ramps to 76 deg)")
    p.add_argument("--noise", metavar="DEG_S", type=finite("the noise", 0.0, 20.0), default=None,
                   help="white noise on the synthetic gyro readings, deg/s 1-sigma (default: 0.8)")
    p.add_argument("--seed", type=count(0, 2**32 - 1), default=None,
                   help="seed of the synthetic noise (default: 2011)")
    p.set_defaults(run=run)


def run(args) -> int:
    from quetzal import paper

    names = ("fig10.png", "fig11.png", "fig12.png", "paper.json")
    out = None if args.no_figures else planned_dir(args.out, names, force=args.force)
    overrides = {k: v for k, v in (("noise_deg_s", args.noise), ("seed", args.seed)) if v is not None}
    report = paper.reproduce(paper.SensorModel(**overrides), ramp_rate_deg_s=args.ramp_rate)
    doc = jsonable(report)
    written = []
    if out is not None:
        from quetzal import plots

        figures = {"fig10.png": plots.fig10_calibration(report.sweep), "fig11.png": plots.fig11_rate(report.fig11),
                   "fig12.png": plots.fig12_angle(report.fig12)}
        make_dir(out)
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
