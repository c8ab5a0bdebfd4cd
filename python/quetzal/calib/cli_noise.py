"""``quetzal noise LOG``: Allan-deviation noise characterisation of a still IMU log.

Reads the log (CSV or a simulator log.npz), runs :mod:`quetzal.calib.noise` on every gyro and
accelerometer axis it has, prints the noise terms and writes a Kalibr imu.yaml and a plot on
request. ``register(subparsers)`` adds the command; the file formats are in docs/calibration.md.
numpy and the analysis load inside the functions, so that ``quetzal --help`` stays instant.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

__all__ = ["register", "run", "Channels", "load_log"]

AXES = ("x", "y", "z")
# Column-name suffix -> (unit, SI per unit). A bare name takes its unit from --unit (gyros) or is m/s^2.
GYRO_SUFFIXES = {"_rad_s": ("rad/s", 1.0), "_dps": ("deg/s", math.pi / 180.0), "_deg_s": ("deg/s", math.pi / 180.0)}
ACC_SUFFIXES = ("_mps2", "_m_s2")
TIME_NAMES = ("t", "t_s", "time_s", "time")
UNITS = {"rad/s": 1.0, "deg/s": math.pi / 180.0}


class LogError(ValueError):
    """A log that cannot be read or analysed; the message is one line."""


@dataclass(frozen=True)
class Channels:
    """The axes of one log: ``data`` (N, k) in SI (rad/s, m/s^2), one column per name in ``names``."""

    names: tuple
    sensors: tuple
    data: np.ndarray
    sample_rate_hz: float
    kind: str
    notes: tuple = ()


def _rate_from_time(t: np.ndarray, what: str, first_row: int) -> float:
    """1 / period of uniform time stamps; ``first_row`` numbers t[0] in messages (a CSV's header is row 1)."""
    import numpy as np

    if not np.all(np.isfinite(t)):
        raise LogError(f"{what}: time is not finite at row {int(np.flatnonzero(~np.isfinite(t))[0]) + first_row}")
    dt = np.diff(t)
    if len(dt) == 0 or np.any(dt <= 0.0):
        row = int(np.flatnonzero(dt <= 0.0)[0]) + 1 + first_row if len(dt) else first_row
        raise LogError(f"{what}: time does not increase at row {row}")
    # Rounded time stamps wobble by a digit; a dropped or doubled sample moves a step by a whole period.
    med = float(np.median(dt))
    if np.any(np.abs(dt - med) > 0.5 * med):
        raise LogError(f"{what}: time is not uniformly sampled (steps from {dt.min():.6g} to {dt.max():.6g} s, "
                       f"median {med:.6g} s): samples are missing; resample the log, or give --rate to ignore t")
    return (len(t) - 1) / float(t[-1] - t[0])


def _gyro_unit(name: str, unit: str | None) -> tuple[str, float]:
    for suffix, found in GYRO_SUFFIXES.items():
        if name.endswith(suffix):
            if unit is not None and unit != found[0]:
                raise LogError(f"mixed units: column {name} is in {found[0]} but --unit says {unit}")
            return found
    if unit is None:
        raise LogError(f"the unit of gyro column {name!r} is unknown: name it *_rad_s or *_dps, or give --unit")
    return unit, UNITS[unit]


def _pick_columns(header: list[str], columns: str | None) -> list[tuple[str, str, str]]:
    """(channel name, sensor, column) for each axis found."""
    if columns is not None:
        names = [c.strip() for c in columns.split(",")]
        if len(names) not in (3, 6):
            raise LogError(f"--columns takes 3 gyro or 6 gyro and accelerometer names (empty to skip), "
                           f"got {len(names)}")
        chosen = [(f"{'gyro' if k < 3 else 'acc'}_{AXES[k % 3]}", "gyro" if k < 3 else "acc", n)
                  for k, n in enumerate(names) if n]
        for _, _, n in chosen:
            if n not in header:
                raise LogError(f"no column {n!r} in the log (it has: {', '.join(header)})")
        return chosen
    chosen = []
    for sensor, stems in (("gyro", [*GYRO_SUFFIXES, ""]), ("acc", [*ACC_SUFFIXES, ""])):
        for a in AXES:
            found = [f"{sensor}_{a}{s}" for s in stems if f"{sensor}_{a}{s}" in header]
            if len(found) > 1:
                raise LogError(f"columns {' and '.join(found)} both hold {sensor} {a}: choose with --columns")
            chosen += [(f"{sensor}_{a}", sensor, found[0])] if found else []
    if not chosen:
        raise LogError("no gyro or accelerometer columns: expected gyro_x_rad_s or gyro_x_dps ... and acc_x_mps2 "
                       f"..., or name them with --columns (the log has: {', '.join(header)})")
    return chosen


def _load_csv(path: Path, rate, columns, unit) -> Channels:
    import numpy as np

    try:
        with path.open(newline="", encoding="utf-8") as fh:
            rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise LogError(f"{path}: cannot read the log: {getattr(exc, 'strerror', None) or exc}") from None
    if len(rows) < 2:
        raise LogError(f"{path}: no data rows under a header")
    header = [h.strip() for h in rows[0]]
    bad = next((k for k, r in enumerate(rows[1:]) if len(r) != len(header)), None)
    if bad is not None:
        raise LogError(f"{path}: row {bad + 2} has {len(rows[bad + 1])} fields, the header {len(header)}")
    chosen = _pick_columns(header, columns)

    def column(name: str) -> np.ndarray:
        text = [r[header.index(name)].strip() for r in rows[1:]]
        try:
            values = np.array(text, dtype=float)
        except ValueError:
            k = next(k for k, v in enumerate(text) if not _is_float(v))
            raise LogError(f"{path}: row {k + 2}, column {name}: {text[k]!r} is not a number") from None
        if not np.all(np.isfinite(values)):
            raise LogError(f"{path}: row {int(np.flatnonzero(~np.isfinite(values))[0]) + 2}, column {name}: "
                           "not a finite number")
        return values

    gyro_units = {_gyro_unit(c, unit) for _, s, c in chosen if s == "gyro"}
    if len(gyro_units) > 1:
        raise LogError(f"{path}: mixed units in the gyro columns ({', '.join(sorted(u for u, _ in gyro_units))})")
    data = np.column_stack([column(c) * (_gyro_unit(c, unit)[1] if s == "gyro" else 1.0) for _, s, c in chosen])
    notes = []
    if rate is None:
        t_name = next((n for n in TIME_NAMES if n in header), None)
        if t_name is None:
            raise LogError(f"{path}: no time column ({' or '.join(TIME_NAMES)}): add one or give --rate")
        rate = _rate_from_time(column(t_name), str(path), 2)
        notes.append(f"sample rate from column {t_name}")
    return Channels(tuple(n for n, _, _ in chosen), tuple(s for _, s, _ in chosen), data, rate, "CSV", tuple(notes))


def _is_float(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def _load_npz(path: Path, rate) -> Channels:
    import tomllib

    import numpy as np

    from quetzal import sim
    from quetzal.sim import runner, structs

    try:
        log = sim.Log.load(path)
    except ValueError as exc:
        raise LogError(str(exc)) from None
    try:  # the accelerometer counts through the firmware's own chain, as the log's gyro_rate is
        text = log.scenario_text
        data = json.loads(text) if text.lstrip().startswith("{") else tomllib.loads(text)
        scenario = sim.parse_scenario(data, str(path))
        acc = runner.gyro_rates(structs.firmware_settings(scenario).acc, log.acc_raw)
    except (ValueError, tomllib.TOMLDecodeError) as exc:
        raise LogError(f"{path}: cannot rebuild the log's scenario to convert acc_raw: {exc}") from None
    notes = ["gyro: the firmware's gyro_rate; accelerometers: acc_raw through the firmware's chain"]
    moving = float(np.abs(log.omega).max()) if len(log) else 0.0
    if moving > 1e-6:
        notes.append(f"warning: the body turned during the log (up to {math.degrees(moving):.3g} deg/s): "
                     "the deviation includes that motion")
    if rate is None:
        rate = _rate_from_time(np.asarray(log.t), str(path), 0)
    names = tuple(f"{s}_{a}" for s in ("gyro", "acc") for a in AXES)
    return Channels(names, ("gyro",) * 3 + ("acc",) * 3, np.column_stack([log.gyro_rate, acc]), rate,
                    f"simulator log ({log.scenario})", tuple(notes))


def load_log(path, rate: float | None = None, columns: str | None = None, unit: str | None = None) -> Channels:
    """A CSV or a simulator log.npz as :class:`Channels`; :class:`LogError` (one line) when it cannot be used."""
    path = Path(path)
    if not path.is_file():
        raise LogError(f"{path}: no such file")
    with path.open("rb") as fh:
        is_zip = fh.read(4) == b"PK\x03\x04"
    if is_zip or path.suffix == ".npz":
        if columns is not None or unit is not None:
            raise LogError("--columns and --unit apply to CSV logs; a simulator log names its own")
        return _load_npz(path, rate)
    return _load_csv(path, rate, columns, unit)


# ---------------------------------------------------------------------------------------------
# The command


def register(subparsers) -> None:
    """Adds ``noise`` to a subparsers object (``quetzal COMMAND``)."""
    from quetzal.cli import _count, _finite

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
    p.add_argument("--rate", metavar="HZ", type=_finite("the sample rate", 1e-6, 1e7),
                   help="sample rate, Hz (default: from the time column, which must then be uniform)")
    p.add_argument("--columns", metavar="GX,GY,GZ[,AX,AY,AZ]",
                   help="CSV columns of the gyro (and accelerometer) axes; leave a name empty to skip an axis")
    p.add_argument("--unit", choices=sorted(UNITS), help="unit of gyro columns whose names do not say it")
    p.add_argument("--max-tau-fraction", metavar="F", type=_finite("the longest cluster", 0.01, 0.5), default=0.2,
                   help="longest cluster time as a fraction of the log (default: %(default)s)")
    p.add_argument("--confidence", metavar="P", type=_finite("the confidence level", 0.5, 0.999),
                   default=0.683, help="confidence level of the intervals (default: %(default)s, one sigma)")
    p.add_argument("--points", metavar="N", type=_count(2, 100), default=10,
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
    from quetzal.cli import UsageError, check_outputs, jsonable

    check_outputs(args.yaml, args.plot, force=args.force, prog="quetzal noise")
    if args.plot and Path(args.plot).suffix:
        from matplotlib.figure import Figure

        formats = Figure().canvas.get_supported_filetypes()
        if Path(args.plot).suffix[1:].lower() not in formats:
            raise UsageError(f"cannot write a plot as {Path(args.plot).suffix!r}: use one of "
                             + ", ".join(f".{f}" for f in sorted(formats)))
    try:
        ch = load_log(args.log, args.rate, args.columns, args.unit)
    except LogError as exc:
        raise UsageError(str(exc) if str(exc).startswith(str(args.log)) else f"{args.log}: {exc}") from None
    axes, notes = [], list(ch.notes)
    for k, (name, sensor) in enumerate(zip(ch.names, ch.sensors)):
        if np.ptp(ch.data[:, k]) == 0.0:  # e.g. noise well below one ADC count: nothing to measure
            notes.append(f"{name} never changes over the log (noise below one count?): skipped")
            continue
        try:
            axes.append(noise.analyse_axis(ch.data[:, k], ch.sample_rate_hz, name, sensor,
                                           max_fraction=args.max_tau_fraction, confidence=args.confidence,
                                           points_per_decade=args.points))
        except noise.NoiseInputError as exc:
            raise UsageError(f"{args.log}: {name}: {exc}") from None
    if not axes:
        raise UsageError(f"{args.log}: no axis changes over the log: there is no noise to measure")
    try:
        yaml_text = noise.kalibr_yaml(axes, ch.sample_rate_hz, args.rostopic, Path(args.log).name) if args.yaml \
            else None
    except noise.NoiseInputError as exc:
        raise UsageError(f"{args.log}: {exc}") from None
    written = []
    try:
        if yaml_text is not None:
            Path(args.yaml).write_text(yaml_text, encoding="utf-8")
            written.append(args.yaml)
        if args.plot:
            noise.figure(axes, f"quetzal noise: {Path(args.log).name}").savefig(args.plot, dpi=110)
            written.append(args.plot)
    except OSError as exc:
        raise UsageError(f"cannot write output: {exc.strerror or exc}") from None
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
    from quetzal.cli import text_table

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
