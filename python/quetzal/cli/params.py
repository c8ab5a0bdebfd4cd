"""``quetzal params CAL.json [MOTORS.json] --out PARAMS.json``: calibrations in, firmware parameters out.

:func:`register` adds the top-level ``params`` command; the conversion is
:mod:`quetzal.calib.params`, the file format docs/calibration.md ("Into the firmware").
Exit codes as quetzal.cli.
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

from quetzal.clitypes import finite
from quetzal.errors import UsageError
from quetzal.outputs import check_outputs

PROG = "quetzal params"
FLOAT32_MAX = 3.4028234663852886e38


def register(subparsers) -> None:
    """Adds the ``params`` command to ``subparsers`` (quetzal's top level)."""
    p = subparsers.add_parser(
        "params", help="turn gyro (and accelerometer, motor) calibration JSON into a firmware parameter file",
        description="Converts the gyro calibration of `quetzal calibrate gyro` (raw units) into the firmware's "
                    "reading units, cal_bias = c bias - z and cal_matrix = matrix / c, with c and z from the "
                    "firmware's ADC chain (the C defaults, or a scenario's [firmware.gyro]), and the motor "
                    "calibration of `quetzal calibrate motors` into the ESC's min/max duty per motor, and "
                    "the delay of `quetzal calibrate latency` into the estimator's latency_s. Writes "
                    "JSON whose firmware tables (gyro, esc, acc, ahrs) `quetzal sim --params` lays over a "
                    "scenario. An axis the calibration left uncalibrated keeps the nominal scale, with a note.")
    p.add_argument("calibration", metavar="CAL.json", help="gyro calibration from quetzal calibrate gyro")
    p.add_argument("motors", metavar="MOTORS.json", nargs="?", help="motor calibration from quetzal calibrate motors")
    p.add_argument("--acc", metavar="ACC.json", help="accelerometer calibration from quetzal calibrate acc "
                   "(writes firmware.acc with the C core's accelerometer chain)")
    p.add_argument("--latency", metavar="LATENCY.json", help="gyro delay from quetzal calibrate latency "
                   "(writes firmware.ahrs latency_s, the estimator's EST_LATENCY: the delay less half the "
                   "estimator's period)")
    p.add_argument("--estimator-rate", metavar="HZ", type=finite("the estimator rate", 1e-3, 1e6), default=None,
                   help="the rate the firmware's estimator updates at, for --latency (default: --scenario's "
                        "[firmware] rate_hz / ahrs_divider, else the firmware's default)")
    p.add_argument("--out", metavar="PARAMS.json", required=True, help="the parameter file to write")
    p.add_argument("--scenario", metavar="SCENARIO",
                   help="take the firmware's ADC chain from this scenario's [firmware.gyro] (default: the C defaults)")
    p.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    p.add_argument("--json", action="store_true", help="also print the parameter file on stdout")
    p.set_defaults(run=run)


class _NonFinite(float):
    """NaN or Infinity as Python's json reads them (JSON itself has no such numbers), marked so
    that the field holding one can be named."""


def _read_json(path: str) -> dict:
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"), parse_constant=_NonFinite)
    except OSError as exc:
        raise UsageError(f"cannot read {path!r}: {exc.strerror or exc}", PROG) from None
    except UnicodeDecodeError:
        raise UsageError(f"{path}: not a text file", PROG) from None
    except json.JSONDecodeError as exc:
        raise UsageError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})", PROG) from None
    where = _non_finite(doc, "")
    if where is not None:
        raise UsageError(f"{path}: {where[0]} is {where[1]}, not a finite number (a calibration that could not "
                         "fit a value writes null)", PROG)
    return doc


def _non_finite(value, where: str, limit: float = math.inf):
    """(field, text) of the first NaN/Infinity (or number beyond ``limit``) in a JSON document, e.g.
    ("matrix[0][1]", "NaN"); None if there is none."""
    if isinstance(value, _NonFinite) or (isinstance(value, float) and not abs(value) <= limit):
        text = str(value).replace("nan", "NaN").replace("inf", "Infinity")
        return where or "the document", text if not math.isfinite(value) else f"{value:g}"
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for key, item in items:
        found = _non_finite(item, f"{where}.{key}" if isinstance(key, str) and where else
                            key if isinstance(key, str) else f"{where}[{key}]", limit)
        if found is not None:
            return found
    return None


def _scenario(path: str | None):
    """--scenario, loaded once for both the ADC chain and the estimator rate (None without it)."""
    if path is None:
        return None
    from quetzal import sim
    from quetzal.cli.sim import _scenario_path

    try:
        return sim.load_scenario(_scenario_path(path))
    except sim.ScenarioError as exc:
        raise UsageError(str(exc), PROG) from None


def _chain(sc):
    from quetzal.calib import params

    base = params.default_chain()
    if sc is None:
        return base
    # Only its analog chain is used: its calibration is what the parameter file replaces.
    return params.chain_from_scenario_gyro(dict(sc.firmware.gyro), base)


def _estimator_rate(args, sc) -> float:
    """The estimator's update rate: --estimator-rate, --scenario's firmware, or the C default."""
    if args.estimator_rate is not None:
        return args.estimator_rate
    if sc is not None:
        return sc.firmware.rate_hz / sc.firmware.vehicle.get("ahrs_divider", 1)
    from quetzal.core import lib

    s = lib.qz_vehicle_default_settings()
    return float(s.imu_rate_hz) / s.ahrs_divider


def run(args) -> int:
    from quetzal.calib import params

    check_outputs(args.out, force=args.force, prog=PROG)
    out = Path(args.out)
    cal = _read_json(args.calibration)
    motors = _read_json(args.motors) if args.motors else None
    acc = _read_json(args.acc) if getattr(args, "acc", None) else None
    lat = _read_json(args.latency) if getattr(args, "latency", None) else None
    sc = _scenario(args.scenario)
    chain = _chain(sc)
    sources = {"gyro": args.calibration, **({"motors": args.motors} if args.motors else {}),
               **({"chain": args.scenario} if args.scenario else {}), **({"acc": args.acc} if acc else {}),
               **({"latency": args.latency} if lat is not None else {})}
    try:
        doc = params.params_document(cal, chain, motors, sources, acc=acc, latency=lat,
                                     estimator_rate_hz=_estimator_rate(args, sc) if lat is not None else None)
    except params.ParamsError as exc:
        raise UsageError(str(exc), PROG) from None
    # The firmware holds floats: a value beyond float32's range (1e308 in a calibration) would be
    # infinite there, however finite it is here.
    where = _non_finite(doc["firmware"], "firmware", FLOAT32_MAX)
    if where is not None:
        raise UsageError(f"{where[0]} would be {where[1]}, beyond the firmware's float range: the calibration's "
                         "values are out of range", PROG)
    text = json.dumps(doc, indent=1) + "\n"
    try:
        tmp = out.with_name(out.name + ".tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, out)
    except OSError as exc:
        raise UsageError(f"cannot write {args.out!r}: {exc.strerror or exc}", PROG) from None
    stream = sys.stderr if args.json else sys.stdout
    if args.json:
        print(text, end="")
    else:
        print(summary_text(doc))
    print(f"wrote {args.out}", file=stream)
    return 0


def summary_text(doc: dict) -> str:
    gyro = doc["firmware"]["gyro"]
    lines = [f"Quetzal firmware parameters: gyro from the {doc['gyro_model']} model in {doc['gyro_raw_unit']}, "
             f"calibrated axes: {doc['calibrated_axes'] or 'none'}",
             "  omega = cal_matrix (reading - cal_bias); cal_matrix in mrad/s per reading unit, cal_bias in readings"]
    for i, axis in enumerate("xyz"):
        row = " ".join(f"{1e3 * v:+9.5f}" for v in gyro["cal_matrix"][i])
        lines.append(f"  {axis}  cal_bias {gyro['cal_bias'][i]:+9.4f}   cal_matrix {row}")
    esc = doc["firmware"].get("esc")
    if esc:
        lines.append("  esc duty % per motor: min " + " ".join(f"{v:.2f}" for v in esc["min_duty_pct"])
                     + ", max " + " ".join(f"{v:.2f}" for v in esc["max_duty_pct"]))
    ahrs = doc["firmware"].get("ahrs")
    if ahrs:
        lines.append(f"  ahrs latency_s {ahrs['latency_s']:.6f} s (EST_LATENCY)")
    lines += [f"note: {n}" for n in doc["notes"]]
    return "\n".join(lines)
