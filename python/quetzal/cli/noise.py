"""``quetzal noise LOG``: Allan-deviation noise characterisation of a still IMU log.

Reads the log (CSV or a simulator log.npz, :mod:`quetzal.calib.noise_io`), runs
:mod:`quetzal.calib.noise` on every gyro and accelerometer axis it has, prints the noise terms and
writes a Kalibr imu.yaml and a plot on request. ``register(subparsers)`` adds the command; the file
formats are in docs/calibration.md. numpy and the analysis load inside the functions, so that
``quetzal --help`` stays instant.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from quetzal.calib.noise_io import UNITS, Channels, LogError, load_log
from quetzal.clitypes import count, finite
from quetzal.errors import UsageError
from quetzal.numerics import quiet_numerics, require_finite
from quetzal.outputs import check_outputs, check_plot
from quetzal.report import jsonable, text_table

__all__ = ["register", "run", "Channels", "load_log"]

PROG = "quetzal noise"


def register(subparsers) -> None:
    """Adds ``noise`` to a subparsers object (``quetzal COMMAND``)."""
    p = subparsers.add_parser(
        "noise", help="Allan-deviation noise characterisation of a still IMU log; Kalibr imu.yaml",
        description="Overlapping Allan deviation of every gyro and accelerometer axis of LOG, recorded with the "
                    "IMU still, with chi^2 confidence intervals, and its noise terms: white noise (angle or "
                    "velocity random walk) from the -1/2 slope line at tau = 1 s, bias instability (the curve's "
                    "minimum and minimum/0.664), random walk from the +1/2 slope line at tau = 3 s. LOG is a "
                    "CSV with a header (t in s; gyro_x_rad_s or gyro_x_dps ...; acc_x_mps2 ...) or a simulator "
                    "log.npz. See docs/calibration.md.",
        epilog="Exit codes: 0 success, 2 bad input (one line on stderr).")
    p.add_argument("log", metavar="LOG", help="CSV log or simulator log.npz")
    p.add_argument("--rate", metavar="HZ", type=finite("the sample rate", 1e-6, 1e7),
                   help="sample rate, Hz (default: from the time column, which must then be uniform)")
    p.add_argument("--columns", metavar="GX,GY,GZ[,AX,AY,AZ]",
                   help="CSV columns of the gyro (and accelerometer) axes; leave a name empty to skip an axis")
    p.add_argument("--unit", choices=sorted(UNITS), help="unit of gyro columns whose names do not say it")
    p.add_argument("--max-tau-fraction", metavar="F", type=finite("the longest cluster", 0.01, 0.5), default=0.2,
                   help="longest cluster time as a fraction of the log (default: %(default)s)")
    p.add_argument("--confidence", metavar="P", type=finite("the confidence level", 0.5, 0.999),
                   default=0.683, help="confidence level of the intervals (default: %(default)s, one sigma)")
    p.add_argument("--points", metavar="N", type=count(2, 100), default=10,
                   help="cluster times per decade (default: %(default)s)")
    p.add_argument("--yaml", metavar="FILE", help="write a Kalibr imu.yaml (needs all six axes)")
    p.add_argument("--rostopic", metavar="TOPIC", default="/imu0", help="rostopic in the yaml (default: %(default)s)")
    p.add_argument("--plot", metavar="FILE", help="write the log-log Allan deviation plot (PNG, SVG, PDF)")
    p.add_argument("--json", action="store_true", help="print one JSON document instead of the tables")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.set_defaults(run=run, func=run)


def run(args) -> int:
    import numpy as np

    from quetzal.calib import noise

    check_outputs(args.yaml, args.plot, force=args.force, prog=PROG)
    check_plot(args.plot, PROG)
    try:
        ch = load_log(args.log, args.rate, args.columns, args.unit)
    except LogError as exc:
        raise UsageError(str(exc) if str(exc).startswith(str(args.log)) else f"{args.log}: {exc}", PROG) from None
    axes, notes = [], list(ch.notes)
    for k, (name, sensor) in enumerate(zip(ch.names, ch.sensors)):
        if np.ptp(ch.data[:, k]) == 0.0:  # e.g. noise well below one ADC count: nothing to measure
            notes.append(f"{name} never changes over the log (noise below one count?): skipped")
            continue
        try:
            with quiet_numerics():
                axis = noise.analyse_axis(ch.data[:, k], ch.sample_rate_hz, name, sensor,
                                          max_fraction=args.max_tau_fraction, confidence=args.confidence,
                                          points_per_decade=args.points)
        except noise.NoiseInputError as exc:
            raise UsageError(f"{args.log}: {name}: {exc}", PROG) from None
        require_finite({"the white noise": axis.white.value, "the bias instability": axis.bias.value,
                        "the random walk": axis.random_walk.value}, f"{args.log}: {name}", PROG)
        axes.append(axis)
    if not axes:
        raise UsageError(f"{args.log}: no axis changes over the log: there is no noise to measure", PROG)
    try:
        yaml_text = noise.kalibr_yaml(axes, ch.sample_rate_hz, args.rostopic, Path(args.log).name) if args.yaml \
            else None
    except noise.NoiseInputError as exc:
        raise UsageError(f"{args.log}: {exc}", PROG) from None
    written = []
    try:
        if yaml_text is not None:
            Path(args.yaml).write_text(yaml_text, encoding="utf-8")
            written.append(args.yaml)
        if args.plot:
            noise.figure(axes, f"quetzal noise: {Path(args.log).name}").savefig(args.plot, dpi=110)
            written.append(args.plot)
    except OSError as exc:
        raise UsageError(f"cannot write output: {exc.strerror or exc}", PROG) from None
    n = ch.data.shape[0]
    doc = {"format_version": 1, "log": str(args.log), "kind": ch.kind, "samples": n,
           "sample_rate_hz": ch.sample_rate_hz, "duration_s": n / ch.sample_rate_hz,
           "confidence": args.confidence, "notes": notes, "files": written,
           "axes": [{"name": a.name, "sensor": a.sensor, "lsb_si": a.lsb, **noise.in_units(a),
                     "allan": {k: getattr(a.allan, k) for k in ("tau", "adev", "low", "high", "edf", "slope")}}
                    for a in axes]}
    if args.json:
        print(json.dumps(jsonable(doc), indent=1))
    else:
        print(_text(doc, axes))
    return 0


def _text(doc: dict, axes) -> str:
    from quetzal.calib import noise

    out = [f"Quetzal noise: {doc['log']} ({doc['kind']}, {doc['samples']} samples at {doc['sample_rate_hz']:.6g} Hz, "
           f"{doc['duration_s']:.1f} s); intervals at {doc['confidence']:.1%} confidence"]
    out += [f"  {n}" for n in doc["notes"]]
    for sensor, title in (("gyro", "Gyroscopes"), ("acc", "Accelerometers")):
        labels, rows = noise.unit_labels(sensor), []
        for a in (a for a in axes if a.sensor == sensor):
            rows.append(_line_row(a.name, labels["white"], a.white))
            if a.lsb is not None:  # white quantisation of the rate, already inside the line above
                floor = a.lsb / math.sqrt(12.0 * doc["sample_rate_hz"])
                rows.append(["", "  of it, quantisation", f"{floor:.4g} {labels['white'][1]}",
                             f"LSB {a.lsb:.4g} {labels['bias'][1]}", "", "LSB/sqrt(12 f_s)"])
            name, si, alt, factor = labels["bias"]
            b = a.bias
            rows.append(["", f"{name}, curve min", f"{b.minimum:.4g} {si}", f"{b.minimum * factor:.4g} {alt}",
                         f"{b.low:.3g} - {b.high:.3g}",
                         f"at {b.tau:.3g} s" + (" (range end: a bound)" if b.at_edge else "")])
            rows.append(["", f"{name}, min / 0.664", f"{b.value:.4g} {si}", f"{b.value * factor:.4g} {alt}", "",
                         ""])
            rows.append(_line_row("", labels["random_walk"], a.random_walk))
        if rows:
            out += ["", title, text_table(["axis", "term", "value", "datasheet unit", "interval", "from"], rows)]
    if doc["files"]:
        out += ["", "wrote " + ", ".join(doc["files"])]
    return "\n".join(out)


def _line_row(axis: str, label: tuple, fit) -> list[str]:
    name, si, alt, factor = label
    where = (f"line on {fit.tau_min:.3g}-{fit.tau_max:.3g} s ({fit.points} pts)" if fit.kind == "fit"
             else f"bound at {fit.tau_min:.3g} s")
    return [axis, f"{name} (tau={fit.tau_ref:g} s)", f"{fit.value:.4g} {si}", f"{fit.value * factor:.4g} {alt}",
            f"{fit.low:.3g} - {fit.high:.3g}", where]
