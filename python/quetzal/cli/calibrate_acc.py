"""``quetzal calibrate acc``: static multi-position logs in, the accelerometer calibration JSON out.

:func:`register` adds ``acc`` to the ``calibrate`` group's subparsers. Exit codes as quetzal.cli:
0, or 2 with one line on stderr for bad input.
"""

from __future__ import annotations

import math
from pathlib import Path

from quetzal.clitypes import finite
from quetzal.errors import UsageError
from quetzal.numerics import quiet_numerics, require_finite
from quetzal.outputs import check_outputs, check_plot
from quetzal.report import text_table, write_and_print

PROG = "quetzal calibrate acc"


def register(subparsers) -> None:
    """Adds the ``acc`` subcommand to ``subparsers`` (the ``calibrate`` group's)."""
    p = subparsers.add_parser(
        "acc", help="accelerometer calibration from still orientations (six-position / Tedaldi)",
        description="Finds the still windows (low accelerometer and gyro variance for --min-still s) in each "
                    "LOG, averages them and fits raw = K f + b with |f| = g in every window (or f = the "
                    "reference when a simulator rate-table log knows it): --model scale_bias fits per-axis "
                    "scale and bias (6 orientations or more), --model full adds cross-axis terms (9 "
                    "orientations, or 6 with references). Writes f = matrix (raw - bias) to --out. LOG is a "
                    "CSV (t, acc_x..z, optional gyro_x..z; docs/calibration.md) or a simulator log.npz.")
    p.add_argument("logs", metavar="LOG", nargs="+", help="CSV or simulator log.npz; several are fitted together")
    p.add_argument("--model", choices=("scale_bias", "full"), default="scale_bias",
                   help="error model (default: %(default)s)")
    p.add_argument("--out", metavar="FILE.json", help="write the calibration JSON to FILE")
    p.add_argument("--plot", metavar="FILE.png", help="write the figure (window norms before and after) to FILE")
    p.add_argument("--force", action="store_true", help="overwrite --out and --plot if they exist")
    p.add_argument("--json", action="store_true", help="print the JSON document instead of the tables")
    p.add_argument("--sensor-id", metavar="ID", default="", help="sensor identifier stored in the JSON")
    p.add_argument("--raw-unit", choices=("auto", "counts", "m/s^2"), default="auto",
                   help="unit of the CSV readings (default: auto, whole numbers are counts)")
    p.add_argument("--gravity", metavar="M_S2", type=finite("the gravity", 1.0, 30.0), default=None,
                   help="local gravity, m/s^2 (default: the simulator's, else 9.80665)")
    p.add_argument("--min-still", metavar="S", type=finite("the still duration", 1e-3, 1e6), default=1.0,
                   help="shortest still window, s (default: %(default)s)")
    p.add_argument("--acc-tol", metavar="STD", type=finite("the accelerometer tolerance", 1e-9, 1e6),
                   help="largest accelerometer std in a still window, raw units (default: 2 counts or 0.2 m/s^2)")
    p.set_defaults(run=run)


def run(args) -> int:
    import numpy as np

    from quetzal.calib import acc, acc_io

    check_outputs(args.out, args.plot, force=args.force, prog=PROG)
    check_plot(args.plot, PROG)
    settings = {"min_still_s": args.min_still, "acc_tol": args.acc_tol, "gravity_mps2": args.gravity}
    try:
        records = [acc_io.read_log(path, args.raw_unit) for path in args.logs]
        with quiet_numerics():
            cal = acc.calibrate(records, args.model, gravity_mps2=args.gravity, min_duration_s=args.min_still,
                                acc_tol=args.acc_tol)
            require_finite({"the matrix": cal.matrix, "the bias": cal.bias,
                            "the residual rms": cal.residual_rms_mps2}, "the accelerometer fit", PROG)
            doc = acc_io.calibration_document(cal, records, sensor_id=args.sensor_id, settings=settings)
    except acc.AccCalibrationError as exc:
        raise UsageError(str(exc), PROG) from None
    except np.linalg.LinAlgError:  # the fitted matrix has no inverse (the sensitivity of the JSON)
        raise UsageError("the accelerometer fit is singular: the data do not determine it", PROG) from None
    return write_and_print(doc, lambda: _figure(cal), lambda: summary_text(cal, len(records)), out=args.out,
                           plot=args.plot, as_json=args.json, prog=PROG)


def _figure(cal):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from quetzal.calib.acc import apply_calibration

    means = np.array([w.raw_mean for w in cal.windows])
    fig, ax = plt.subplots(figsize=(7, 3.5))
    k = np.arange(len(means))
    ax.plot(k, np.linalg.norm(apply_calibration(cal, means), axis=1) - cal.gravity_mps2, "o", label="calibrated")
    ax.set_xlabel("still window")
    ax.set_ylabel("|f| - g, m/s^2")
    ax.set_title(f"accelerometer calibration ({cal.model}), residual rms {cal.residual_rms_mps2:.4f} m/s^2")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.legend()
    fig.tight_layout()
    return fig


def summary_text(cal, n_logs: int) -> str:
    unit = cal.raw_unit
    f3 = lambda v, d: " ".join(f"{x:+.{d}f}" if math.isfinite(x) else "-" for x in v)  # noqa: E731
    out = [f"Quetzal accelerometer calibration: {cal.model} model ({cal.parameters} parameters"
           f"{', against reference orientations' if cal.referenced else ''}), readings in {unit}, "
           f"{len(cal.windows)} still windows ({cal.orientations} orientations) from {n_logs} log(s)", "",
           "Still windows (means)"]
    out.append(text_table(["source", "t from s", "to s", "n", f"raw mean x y z {unit}", "residual m/s^2"],
                          [[Path(w.source).name, f"{w.t_start_s:.1f}", f"{w.t_end_s:.1f}", w.samples,
                            f3(w.raw_mean, 3), f"{r:+.4f}"] for w, r in zip(cal.windows, cal.residuals_mps2)]))
    out += ["", f"f = matrix (raw - bias): bias in {unit}, matrix in m/s^2 per {unit} (+- standard errors)"]
    rows = [[a, f"{cal.bias[i]:+.4f}", f"{cal.bias_se[i]:.4f}", *(f"{v:+.6f}" for v in cal.matrix[i]),
             " ".join(f"{v:.6f}" for v in cal.matrix_se[i])] for i, a in enumerate("xyz")]
    out.append(text_table(["axis", "bias", "+-", "matrix x", "y", "z", "+- x y z"], rows))
    out += ["", f"residual rms {cal.residual_rms_mps2:.4f} m/s^2, max {cal.residual_max_mps2:.4f} m/s^2 "
            f"(g = {cal.gravity_mps2:g} m/s^2)"]
    out += [f"note: {n}" for n in cal.notes]
    return "\n".join(out)
