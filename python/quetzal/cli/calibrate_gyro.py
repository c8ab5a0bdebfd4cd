"""``quetzal calibrate gyro``: rate-table logs in, the calibration JSON (and a Fig. 10-style plot) out.

:func:`register` adds ``gyro`` to the ``calibrate`` group's subparsers and sets
``run`` as quetzal.cli's ``main`` expects. Exit codes as quetzal.cli: 0, or 2
with one line on stderr for bad input.
"""

from __future__ import annotations

import math
from pathlib import Path

from quetzal.clitypes import finite
from quetzal.errors import UsageError
from quetzal.numerics import quiet_numerics, require_finite
from quetzal.outputs import check_outputs, check_plot
from quetzal.report import text_table, write_and_print

PROG = "quetzal calibrate gyro"


def register(subparsers) -> None:
    """Adds the ``gyro`` subcommand to ``subparsers`` (the ``calibrate`` group's)."""
    p = subparsers.add_parser(
        "gyro", help="rate-gyro calibration from rate-table logs (the paper's fit or a full error model)",
        description="Finds the constant-rate plateaus in each LOG, averages them and fits reading = S rate + b: "
                    "--model paper fits each axis alone as the paper's (1.10)-(1.12); --model full fits scale, "
                    "cross-axis terms and bias at once, plus g-sensitivity and a temperature polynomial of the bias "
                    "when the data allow. Prints the plateaus and parameters (or --json) and writes the "
                    "calibration, omega = matrix (raw - bias) in rad/s, to --out. LOG is a CSV (t, ref_x..z in "
                    "deg/s, raw_x..z, optional temp_c and acc_x..z; docs/calibration.md) or a simulator log.npz "
                    "of a rate-table run; give one log per axis to calibrate all three.")
    p.add_argument("logs", metavar="LOG", nargs="+", help="CSV or simulator log.npz; several are fitted together")
    p.add_argument("--model", choices=("paper", "full"), default="full", help="error model (default: %(default)s)")
    p.add_argument("--out", metavar="FILE.json", help="write the calibration JSON to FILE")
    p.add_argument("--plot", metavar="FILE.png", help="write the figure (readings and fit, corrected error) to FILE")
    p.add_argument("--force", action="store_true", help="overwrite --out and --plot if they exist")
    p.add_argument("--json", action="store_true", help="print the JSON document instead of the tables")
    p.add_argument("--sensor-id", metavar="ID", default="", help="sensor identifier stored in the JSON")
    p.add_argument("--raw-unit", choices=("auto", "counts", "deg/s"), default="auto",
                   help="unit of the CSV readings (default: auto, whole numbers are counts)")
    p.add_argument("--tolerance", metavar="DEG_S", type=finite("the tolerance", 1e-6, 1e3), default=0.2,
                   help="how constant the reference must stay on a plateau, deg/s (default: %(default)s)")
    p.add_argument("--min-plateau", metavar="S", type=finite("the plateau duration", 1e-6, 1e6), default=2.0,
                   help="shortest plateau, s (default: %(default)s)")
    p.add_argument("--settle", metavar="S", type=finite("the settling margin", 0.0, 1e6), default=0.5,
                   help="samples dropped at each end of a plateau, s (default: %(default)s)")
    p.add_argument("--temp-degree", choices=("auto", "0", "1", "2", "3"), default="auto",
                   help="temperature polynomial of the bias, full model (default: auto, chosen on the rest plateaus)")
    p.add_argument("--g-sensitivity", choices=("auto", "on", "off"), default="auto",
                   help="fit the g-sensitivity, full model (default: auto, when the orientations allow it and, "
                        "with the drift model, when it is significant)")
    p.add_argument("--drift", choices=("auto", "off"), default="auto",
                   help="full model: the bias as a random walk from each log's start, its size estimated "
                        "(auto, default), or a constant bias (off)")
    p.set_defaults(run=run)


def run(args) -> int:
    from quetzal.calib import gyro, gyro_io

    check_outputs(args.out, args.plot, force=args.force, prog=PROG)
    check_plot(args.plot, PROG)
    settings = {"tolerance_dps": args.tolerance, "min_duration_s": args.min_plateau, "settle_s": args.settle,
                "temp_degree": args.temp_degree, "g_sensitivity": args.g_sensitivity, "drift": args.drift}
    try:
        records = [gyro_io.read_log(path, args.raw_unit) for path in args.logs]
        with quiet_numerics():
            cal = gyro.calibrate(records, args.model, tolerance_dps=args.tolerance, min_duration_s=args.min_plateau,
                                 settle_s=args.settle, g_sensitivity=args.g_sensitivity, drift=args.drift,
                                 temp_degree=args.temp_degree if args.temp_degree == "auto" else int(args.temp_degree))
            doc = gyro_io.calibration_document(cal, records, sensor_id=args.sensor_id, settings=settings)
    except gyro.GyroCalibrationError as exc:
        raise UsageError(str(exc), PROG) from None
    # An axis the paper's model did not see is null by design; what was fitted must be a number.
    fitted = ["xyz".index(a) for a in cal.axes]
    require_finite({"the matrix": cal.matrix[fitted], "the bias": cal.bias[fitted],
                    "the residual rms": cal.residual_rms_dps}, "the gyro fit", PROG)
    return write_and_print(doc, lambda: _figure(cal), lambda: summary_text(cal, len(records)), out=args.out,
                           plot=args.plot, as_json=args.json, prog=PROG)


def _figure(cal):
    from quetzal.calib.gyro_plot import calibration_figure

    return calibration_figure(cal)


def summary_text(cal, n_logs: int) -> str:
    """The plateau table, the parameters and the fit quality as aligned text."""
    unit = cal.raw_unit
    out = [f"Quetzal gyro calibration: {cal.model} model, readings in {unit}, {int(cal.used.sum())} of "
           f"{len(cal.plateaus)} plateaus used, from {n_logs} log(s)", "", "Plateaus (mean over the kept samples)"]
    f3 = lambda v, d: " ".join(f"{x:+.{d}f}" if math.isfinite(x) else "-" for x in v)  # noqa: E731
    per = "count" if unit == "counts" else unit
    out.append(text_table(
        ["source", "t from s", "to s", "n", "kind", "ref x y z deg/s", f"raw mean x y z {unit}", "residual deg/s"],
        [[Path(p.source).name, f"{p.t_start_s:.1f}", f"{p.t_end_s:.1f}", p.samples,
          p.kind + ("*" if p.saturated else ""), f3(p.ref_dps, 2), f3(p.raw_mean, 3), f3(r, 3) if u else "-"]
         for p, u, r in zip(cal.plateaus, cal.used, cal.residuals_dps)]))
    if cal.lines:
        out += ["", "The paper's fit reading = m rate + b (1.10)-(1.12), "
                    "corrected rate = (reading - b) / m (1.13)-(1.15)"]
        out.append(text_table(["axis", "m", "+-", "b", "+-", "gain 1/m", "points"],
                              [[ln.axis, f"{ln.m:.5f}", f"{ln.m_se:.5f}", f"{ln.b:+.4f}", f"{ln.b_se:.4f}",
                                f"{ln.gain:.5f}", len(ln.rates_dps)] for ln in cal.lines]))
    out += ["", f"omega = matrix (raw - bias): bias in {unit}, matrix in mrad/s per {per} (+- standard errors)"]
    rows = []
    for i, axis in enumerate("xyz"):
        rows.append([axis, f"{cal.bias[i]:+.4f}", f"{cal.bias_se[i]:.4f}",
                     *(f"{1e3 * v:+.5f}" for v in cal.matrix[i]), " ".join(f"{1e3 * v:.5f}" for v in cal.matrix_se[i])])
    out.append(text_table(["axis", "bias", "+-", "matrix x", "y", "z", "+- x y z"], rows))
    if cal.g_sensitivity is not None:
        out += ["", f"g-sensitivity, {unit} per m/s^2 (+- standard errors)"]
        out.append(text_table(["axis", "x", "y", "z", "+- x y z"],
                              [[a, *(f"{v:+.5f}" for v in cal.g_sensitivity[i]),
                                " ".join(f"{v:.5f}" for v in cal.g_sensitivity_se[i])] for i, a in enumerate("xyz")]))
    if cal.temp_degree:
        out += ["", f"bias temperature polynomial, degree {cal.temp_degree} about {cal.temp_ref_c:g} C, "
                f"{unit} per C^k"]
        out.append(text_table(["axis", *(f"k={k}" for k in range(1, cal.temp_degree + 1))],
                              [[a, *(f"{v:+.3e} +- {e:.1e}" for v, e in zip(cal.temp_coeffs[i], cal.temp_coeffs_se[i]))]
                               for i, a in enumerate("xyz")]))
    out += ["", f"residual rms {cal.residual_rms_dps:.4f} deg/s ({cal.residual_rms_ppm_fs:.0f} ppm of the "
            f"{cal.full_scale_dps:.4g} deg/s full scale), max {cal.residual_max_dps:.4f} deg/s"]
    out += [f"note: {n}" for n in cal.notes]
    return "\n".join(out)
