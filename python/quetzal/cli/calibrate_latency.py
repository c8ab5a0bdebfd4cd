"""``quetzal calibrate latency``: rate-table logs in, the gyro's delay and the estimator's ``latency_s`` out.

:func:`register` adds ``latency`` to the ``calibrate`` group's subparsers; the maths is
:mod:`quetzal.calib.latency`, the file format docs/calibration.md ("Latency"). Exit codes as
quetzal.cli: 0, or 2 with one line on stderr for bad input.
"""

from __future__ import annotations

import datetime
from pathlib import Path

from quetzal.clitypes import finite
from quetzal.errors import UsageError
from quetzal.numerics import quiet_numerics, require_finite
from quetzal.outputs import check_outputs, check_plot
from quetzal.report import jsonable, text_table, write_and_print

PROG = "quetzal calibrate latency"
FORMAT_VERSION = 1


def register(subparsers) -> None:
    """Adds the ``latency`` subcommand to ``subparsers`` (the ``calibrate`` group's)."""
    p = subparsers.add_parser(
        "latency", help="the gyro's delay behind the rate table, and the estimator's latency_s from it",
        description="Fits reading(t) = a * table_rate(t - d) + c on the gyro axis that sees the table, for the "
                    "delay d (a grid, then Brent's method), in each LOG; reports d with its uncertainty (the "
                    "larger of the residual's and the spread over the log's rate steps), the scale, the residual "
                    "and the estimator setting latency_s = max(0, d - T/2), T the sample period (the estimator "
                    "takes each sample as the mean rate over the period it ends). The log needs rate steps and "
                    "should be at the firmware's rate. LOG is a simulator log.npz of a rate-table run or the "
                    "CSV of `quetzal calibrate gyro` (t, ref_x..z in deg/s, raw_x..z). Apply the result with "
                    "`quetzal params CAL.json --latency LATENCY.json`.")
    p.add_argument("logs", metavar="LOG", nargs="+", help="CSV or simulator log.npz; the delays are combined")
    p.add_argument("--axis", choices=("x", "y", "z"), help="gyro axis to fit (default: the table's axis in each log)")
    p.add_argument("--out", metavar="LATENCY.json", help="write the result JSON to FILE")
    p.add_argument("--plot", metavar="FILE.png", help="write the figure (residual against delay, the largest step)")
    p.add_argument("--force", action="store_true", help="overwrite --out and --plot if they exist")
    p.add_argument("--json", action="store_true", help="print the JSON document instead of the table")
    p.add_argument("--max-delay", metavar="S", type=finite("the delay search", 1e-4, 0.1), default=0.05,
                   help="search the delay in [-S, S], s (default: %(default)s)")
    p.add_argument("--tolerance", metavar="DEG_S", type=finite("the tolerance", 1e-6, 1e3), default=0.5,
                   help="a rate step is a change of more than this in 50 ms, deg/s (default: %(default)s)")
    p.add_argument("--raw-unit", choices=("auto", "counts", "deg/s"), default="auto",
                   help="unit of the CSV readings (default: auto, whole numbers are counts)")
    p.set_defaults(run=run)


def run(args) -> int:
    from quetzal.calib import gyro_io, latency
    from quetzal.calib.gyro_plateaus import GyroCalibrationError

    check_outputs(args.out, args.plot, force=args.force, prog=PROG)
    check_plot(args.plot, PROG)
    try:
        records = [gyro_io.read_log(path, args.raw_unit) for path in args.logs]
        with quiet_numerics():
            cal = latency.calibrate_latency(records, args.axis, max_delay_s=args.max_delay,
                                            tolerance_dps=args.tolerance)
    except (GyroCalibrationError, latency.LatencyError) as exc:
        raise UsageError(str(exc), PROG) from None
    require_finite({"the delay": cal.delay_s, "latency_s": cal.latency_s,
                    **{f"the scale of {lg.source}": lg.scale for lg in cal.logs}}, "the latency fit", PROG)
    settings = {"axis": args.axis or "table", "max_delay_s": args.max_delay, "tolerance_dps": args.tolerance}
    doc = latency_document(cal, settings=settings)
    return write_and_print(doc, lambda: latency_figure(cal, records), lambda: summary_text(cal), out=args.out,
                           plot=args.plot, as_json=args.json, prog=PROG)


def latency_document(cal, *, settings: dict | None = None, date: str | None = None) -> dict:
    """The result as the JSON document of docs/calibration.md (NaN as null)."""
    logs = [{"source": lg.source, "axis": lg.axis, "reference_axis": lg.reference_axis,
             "sample_rate_hz": lg.sample_rate_hz, "delay_s": lg.delay_s, "delay_se_s": lg.delay_se_s,
             "delay_se_fit_s": lg.se_fit_s, "delay_se_spread_s": lg.se_spread_s, "scale": lg.scale,
             "offset": lg.offset, "residual_rms": lg.residual_rms, "r2": lg.r2, "raw_unit": lg.raw_unit,
             "samples": lg.samples,
             "steps": [{"start_s": s.start_s, "end_s": s.end_s, "change_dps": s.change_dps, "delay_s": s.delay_s}
                       for s in lg.steps]}
            for lg in cal.logs]
    doc = {"format_version": FORMAT_VERSION, "kind": "latency_calibration", "delay_s": cal.delay_s,
           "delay_se_s": cal.delay_se_s, "sample_rate_hz": cal.sample_rate_hz, "latency_s": cal.latency_s,
           "firmware": {"ahrs": {"latency_s": cal.latency_s}}, "logs": logs, "notes": list(cal.notes),
           "settings": settings or {}, "date": date or datetime.date.today().isoformat(),
           "units": {"delay_s": "s", "latency_s": "s, max(0, delay_s - 0.5 / sample_rate_hz)",
                     "scale": "raw units per deg/s of the table", "offset": "raw units",
                     "residual_rms": "raw units"}}
    return jsonable(doc, digits=10)


def summary_text(cal) -> str:
    """The per-log table, the combined delay and the setting, as aligned text."""
    ms = lambda v: f"{1e3 * v:.3f}" if v == v else "-"  # noqa: E731 - NaN prints as "-"
    out = [f"Quetzal gyro latency: reading = a * table_rate(t - d) + c, from {len(cal.logs)} log(s)", ""]
    out.append(text_table(
        ["source", "gyro", "table", "rate Hz", "steps", "d ms", "+- ms", "fit +-", "spread +-", "scale",
         "rms", "unit"],
        [[Path(lg.source).name, lg.axis, lg.reference_axis, f"{lg.sample_rate_hz:.4g}", len(lg.steps),
          f"{1e3 * lg.delay_s:+.3f}", ms(lg.delay_se_s), ms(lg.se_fit_s), ms(lg.se_spread_s), f"{lg.scale:+.4f}",
          f"{lg.residual_rms:.3f}", lg.raw_unit] for lg in cal.logs]))
    out += ["", f"delay d = {1e3 * cal.delay_s:+.3f} +- {1e3 * cal.delay_se_s:.3f} ms at {cal.sample_rate_hz:.4g} Hz",
            f"estimator setting latency_s = max(0, d - T/2) = {cal.latency_s:.6f} s for an estimator at the "
            f"log's rate ([firmware.ahrs] latency_s, parameter EST_LATENCY; quetzal params --latency works it "
            f"out for the firmware's estimator rate)"]
    out += [f"note: {n}" for n in cal.notes]
    return "\n".join(out)


def latency_figure(cal, records):
    """Left: the residual rms against the trial delay, per log. Right: the first log's largest step,
    the readings beside the fit with the delay and without it."""
    import numpy as np
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 4.5), layout="constrained")
    left, right = fig.subplots(1, 2)
    for lg in cal.logs:
        left.plot(1e3 * lg.grid_s, lg.grid_rms, lw=1.0, label=f"{Path(lg.source).name} ({lg.axis})")
        left.axvline(1e3 * lg.delay_s, color="k", lw=0.6, ls=":")
    left.set_xlabel("trial delay d, ms")
    left.set_ylabel("residual rms, raw units")
    left.legend(loc="best", fontsize="x-small")
    lg, rec = cal.logs[0], records[0]
    ref = rec.ref_dps[:, "xyz".index(lg.reference_axis)]
    raw = rec.raw[:, "xyz".index(lg.axis)]
    step = max(lg.steps, key=lambda s: abs(s.change_dps))
    near = (rec.t > step.start_s - 0.03) & (rec.t < step.start_s + 0.1)
    t = rec.t[near]
    right.plot(1e3 * (t - step.start_s), raw[near], ".", ms=4, color="0.4", label="readings")
    for d, style, name in ((lg.delay_s, "-", f"fit, d = {1e3 * lg.delay_s:.2f} ms"), (0.0, "--", "fit, d = 0")):
        right.plot(1e3 * (t - step.start_s), lg.scale * np.interp(t - d, rec.t, ref) + lg.offset, style, lw=1.0,
                   label=name)
    right.set_xlabel(f"time from the step at {step.start_s:.3f} s, ms")
    right.set_ylabel(f"gyro {lg.axis}, {lg.raw_unit}")
    right.legend(loc="best", fontsize="x-small")
    for ax in (left, right):
        ax.grid(alpha=0.3)
    fig.suptitle(f"gyro delay {1e3 * cal.delay_s:+.3f} +- {1e3 * cal.delay_se_s:.3f} ms, latency_s "
                 f"{cal.latency_s:.5f} s", fontsize="medium")
    return fig
