"""``quetzal bench calib``: the gyro calibration's accuracy on simulated rate-table runs, next to imucal.

Issue 5's accuracy targets: on simulated rate-table runs with the paper's 10-bit ADC and the
simulator's default noise (30 s per plateau, both directions, all three axes) the full model
must find the gyro's scale within 0.05 %, its bias within 0.01 deg/s and its misalignment within
0.1 mrad. Every seed simulates six runs, one per mounting ``x, -x, y, -y, z, -z``, each the
plateau rates of a protocol (:mod:`quetzal.bench.calib_protocol`: ``recommended``, the
default, or the paper-like ``legacy``) for 30 s apiece. Quetzal's full model
(:func:`quetzal.calib.calibrate` on what :func:`quetzal.calib.read_sim_log` reads) and imucal's
``TurntableCalibration`` (Ferraris' method: gyro bias and g-sensitivity from the six rest
orientations, scale and misalignment from integrated turning about +x, +y, +z against the
table's angle) are fed the same plateau samples; Ferraris integrates one rotation per axis, so
it takes the turning plateaus whose rate about the sensor axis is positive (from both mountings
of that axis) and leaves the negative ones.

Errors are those of the calibrated output. With the sensor ``raw = S omega + b`` (counts; S
counts per deg/s) and a calibration (S', b'), the output is ``inv(S') (raw - b') = (I + E) omega
- beta`` with ``E = inv(S') S - I`` and ``beta = inv(S') (b' - b)``: the scale error is diag(E)
(%), the misalignment error the off-diagonal of E (rad, small angles; shown in mrad) and the
bias error beta (deg/s of rate). Next to Quetzal's measured RMS the table shows the RMS that its
fits' own standard errors predict (:func:`predicted_errors`): the floor of the protocol for the
model, which the measured figures should match.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from quetzal.bench import calib_protocol
from quetzal.bench.calib_protocol import (  # noqa: F401 - the bench's public names
    GRAVITY,
    PLATEAU_S,
    PROTOCOLS,
    RATE_HZ,
    TABLE_AXES,
    TRUE_BIAS_DPS,
    TRUE_MISALIGNMENT,
    TRUE_SCALE,
    scenario,
    true_model,
    turn_on_bias_floor_dps,
    worst_of,
)

TARGETS = {"scale_pct": 0.05, "bias_dps": 0.01, "misalignment_mrad": 0.1}
UNITS = {"scale_pct": "%", "bias_dps": "deg/s", "misalignment_mrad": "mrad"}
CONFIGS = {
    "default": "the simulator's default gyro noise: white 0.05 deg/s/sqrt(Hz) and a bias random walk of "
               "0.005 deg/s/sqrt(s) (restarting at the true bias in every run)",
    "white": "the same without the bias random walk (bias_rw_density = 0): the methods' floor under white noise",
}


@dataclass(frozen=True)
class Errors:
    """Calibrated-output errors: ``scale_pct`` (3,), ``bias_dps`` (3,), ``misalignment_mrad`` (3, 3), diagonal 0."""

    scale_pct: np.ndarray
    bias_dps: np.ndarray
    misalignment_mrad: np.ndarray

    def worst(self) -> dict:
        return {"scale_pct": float(np.max(np.abs(self.scale_pct))), "bias_dps": float(np.max(np.abs(self.bias_dps))),
                "misalignment_mrad": float(np.max(np.abs(self.misalignment_mrad)))}


@dataclass(frozen=True)
class MethodResult:
    description: str
    errors: tuple        # Errors per seed; empty when the method could not run
    rms: dict            # metric -> RMS over seeds and axes (terms)
    worst: dict          # metric -> largest |error| over seeds and axes
    met: dict            # metric -> worst <= target, or None when not evaluated
    fit_s: float         # wall time of the fits, all seeds
    note: str = ""
    expected: dict = None  # metric -> RMS of the 1-sigma errors the fits' own standard errors predict


@dataclass(frozen=True)
class ConfigResult:
    name: str
    description: str
    methods: dict        # "quetzal" / "imucal" -> MethodResult


@dataclass(frozen=True)
class CalibBench:
    seeds: int
    rate_hz: float
    protocol: str
    rates_dps: tuple     # one run's plateau rates, deg/s about the table axis
    setup: str
    truth: dict
    targets: dict
    configs: tuple
    sim_s: float
    notes: tuple


def output_errors(s_est, b_est, s_true, b_true) -> Errors:
    """The errors of the module docstring for a calibration (S', b') of the sensor (S, b), same units."""
    inv = np.linalg.inv(np.asarray(s_est, float))
    e = inv @ np.asarray(s_true, float) - np.eye(3)
    off = e * (1.0 - np.eye(3))
    return Errors(100.0 * np.diag(e), inv @ (np.asarray(b_est, float) - np.asarray(b_true, float)), 1000.0 * off)


def summarize(errors, targets=TARGETS) -> tuple[dict, dict, dict]:
    """(rms, worst, met) over a sequence of :class:`Errors`; the diagonal of the misalignment is left out."""
    offdiag = ~np.eye(3, dtype=bool)
    pooled = {"scale_pct": np.concatenate([e.scale_pct for e in errors]),
              "bias_dps": np.concatenate([e.bias_dps for e in errors]),
              "misalignment_mrad": np.concatenate([e.misalignment_mrad[offdiag] for e in errors])}
    rms = {k: float(np.sqrt(np.mean(v ** 2))) for k, v in pooled.items()}
    worst = {k: float(np.max(np.abs(v))) for k, v in pooled.items()}
    return rms, worst, {k: worst[k] <= targets[k] for k in pooled}


def _simulate(seed: int, rate_hz: float, random_walk: bool, protocol: str):
    """The six runs of one seed: (records by axis, accelerometer counts by axis)."""
    from quetzal import sim

    records, acc = {}, {}
    for i, axis in enumerate(TABLE_AXES):
        data = scenario(axis, 1000 * seed + i, rate_hz, random_walk, protocol)
        sc = sim.parse_scenario(data, f"bench-calib {axis}")
        log = sim.run(sc)
        records[axis] = record_from_log(log, sc, f"seed {seed} axis {axis}")
        acc[axis] = log.acc_raw.astype(float)
    return records, acc


def record_from_log(log, sc, source: str):
    """What :func:`quetzal.calib.read_sim_log` reads from the saved log, without the 0.4 s npz round trip.

    (A test checks that the two agree.) Constant temperature: these scenarios script none.
    """
    from quetzal.calib import GyroRecord

    axis = np.asarray(sc.mount.params["table_axis_body"], float)
    axis = axis / np.linalg.norm(axis)
    return GyroRecord(t=log.t, ref_dps=np.degrees(log.table_rate)[:, None] * axis, raw=log.gyro_raw.astype(float),
                      raw_unit="counts", temp_c=np.full(len(log.t), float(sc.sensors.imu.get("temperature_c", 25.0))),
                      force_mps2=np.broadcast_to(GRAVITY * axis, (len(log.t), 3)),
                      rails=(0.0, float(calib_protocol.FULL_SCALE)), source=source)


def _fit_quetzal(records):
    from quetzal.calib import calibrate

    cal = calibrate(list(records.values()), "full")
    return cal.sensitivity, cal.bias, cal.plateaus, predicted_errors(cal.sensitivity, cal.sensitivity_se, cal.bias_se)


def predicted_errors(s, s_se, b_se) -> Errors:
    """The 1-sigma output errors that a fit's own standard errors imply, to first order.

    d(inv(S') S) = -inv(S) dS and beta = inv(S) db; the rows of S (and the b_i) are fitted
    separately, so their errors add in quadrature.
    """
    inv2 = np.linalg.inv(np.asarray(s, float)) ** 2
    e = np.sqrt(inv2 @ np.asarray(s_se, float) ** 2)
    return Errors(100.0 * np.diag(e), np.sqrt(inv2 @ np.asarray(b_se, float) ** 2), 1000.0 * e * (1.0 - np.eye(3)))


def _fit_imucal(records, acc, plateaus, rate_hz: float):
    """imucal's TurntableCalibration on the same plateaus: (S, b, angle spread)."""
    from imucal import TurntableCalibration
    from imucal.ferraris_calibration import FerrarisSignalRegions

    def samples(run, kind, positive_about=None):
        rec = records[run]
        keep = np.zeros(len(rec.t), bool)
        for p in plateaus:
            if p.source == rec.source and p.kind == kind and (positive_about is None or p.ref_dps[positive_about] > 0):
                keep |= (rec.t >= p.t_start_s) & (rec.t <= p.t_end_s)
        return keep

    regions, angles = {}, []
    for k, axis in enumerate("xyz"):
        for sign, tag in (("", "p"), ("-", "a")):
            still = samples(sign + axis, "rest")
            regions[f"acc_{axis}_{tag}"] = acc[sign + axis][still]
            regions[f"gyr_{axis}_{tag}"] = records[sign + axis].raw[still]
        # One rotation per axis: the plateaus turning positively about the sensor axis, from both mountings.
        turning = {run: samples(run, axis, k) for run in (axis, "-" + axis)}
        for name, data in (("acc", acc), ("gyr", {run: records[run].raw for run in turning})):
            regions[f"{name}_{axis}_rot"] = np.concatenate([data[run][keep] for run, keep in turning.items()])
        # The table's own angle over the section, as its encoder would give it.
        angles.append(sum(float(records[run].ref_dps[keep, k].sum()) for run, keep in turning.items()) / rate_hz)
    angle = float(np.mean(angles))
    cal = TurntableCalibration(grav=GRAVITY, expected_angle=angle).compute(
        FerrarisSignalRegions(**regions), sampling_rate_hz=rate_hz, from_acc_unit="a.u.", from_gyr_unit="a.u.")
    return cal.K_g @ cal.R_g, cal.b_g, (max(angles) - min(angles)) / angle


def run(seeds: int = 8, rate_hz: float = RATE_HZ, configs=tuple(CONFIGS), protocol: str = "recommended") -> CalibBench:
    """Simulates ``seeds`` x six runs of ``protocol`` per configuration and fits both methods to each seed's runs."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):  # see quetzal.calib.gyro.calibrate
        return _run(seeds, rate_hz, configs, protocol)


def _run(seeds, rate_hz, configs, protocol) -> CalibBench:
    try:
        import imucal
        imucal_version, imucal_note = getattr(imucal, "__version__", "?"), ""
    except ImportError:
        imucal_version, imucal_note = None, "imucal is not installed (pip install imucal): its rows are skipped"
    proto = PROTOCOLS[protocol]
    s_true, b_true = true_model()
    sim_s, out, spreads = 0.0, [], []
    for name in configs:
        errs = {"quetzal": [], "imucal": []}
        predicted = []
        wall = {"quetzal": 0.0, "imucal": 0.0}
        for seed in range(1, seeds + 1):
            t0 = time.perf_counter()
            records, acc = _simulate(seed, rate_hz, name != "white", protocol)
            t1 = time.perf_counter()
            s, b, plateaus, pred = _fit_quetzal(records)
            t2 = time.perf_counter()
            predicted.append(pred)
            errs["quetzal"].append(output_errors(s, b, s_true, b_true))
            if imucal_version is not None and not imucal_note:
                try:
                    s_i, b_i, spread = _fit_imucal(records, acc, plateaus, rate_hz)
                    errs["imucal"].append(output_errors(s_i, b_i, s_true, b_true))
                    spreads.append(spread)
                except Exception as exc:  # noqa: BLE001 - a peer failing is a note, not our failure
                    imucal_note = f"imucal failed: {type(exc).__name__}: {exc}".splitlines()[0]
                    errs["imucal"].clear()
            sim_s += t1 - t0
            wall["quetzal"] += t2 - t1
            wall["imucal"] += time.perf_counter() - t2
        methods = {"quetzal": _method("Quetzal full model: calibrate(records, 'full') on all plateaus of the "
                                      "six runs, the bias as a random walk from each run's start (REML)",
                                      errs["quetzal"], wall["quetzal"], expected=summarize(predicted)[0])}
        positive = "+".join(f"{r:g}" for r in sorted({abs(r) for r in proto.turning}))
        methods["imucal"] = _method(
            f"imucal {imucal_version or '(missing)'} TurntableCalibration (Ferraris): bias from the rest plateaus, "
            "scale and "
            f"misalignment from the {positive} deg/s plateaus integrated, one rotation per axis: those turning "
            "positively about +x, +y, +z (Ferraris has no use for the other direction)", errs["imucal"],
            wall["imucal"], imucal_note)
        out.append(ConfigResult(name, CONFIGS[name], methods))
    notes = [f"imucal's expected_angle is one number for all three axes: the table angles of the three turning "
             f"sections differ by at most {max(spreads):.1e} of it"] if spreads else []
    notes += [imucal_note] if imucal_note else []
    if "default" in configs:
        floor = turn_on_bias_floor_dps(rate_hz)
        terms = 3 * seeds
        notes.append(f"turn-on bias under the random walk: 1-sigma floor sqrt(q n)/scale/sqrt(6 runs) = "
                     f"{np.sqrt(np.mean(floor ** 2)):.4f} deg/s whatever the rates; the worst of {terms} terms "
                     f"is under {worst_of(terms, float(floor.max())):.3f} deg/s half the time, "
                     f"{worst_of(terms, float(floor.max()), 0.95):.3f} deg/s 95 % of the time (docs/benchmarks.md)")
    setup = (f"protocol {protocol} ({proto.summary}): {seeds} seeds x 6 runs (mounting {', '.join(TABLE_AXES)}), each "
             f"{', '.join(f'{r:g}' for r in proto.rates_dps)} deg/s for {PLATEAU_S:g} s apiece; 10-bit ADC, gyro "
             f"and firmware at {rate_hz:g} Hz")
    truth = {"scale": TRUE_SCALE, "bias_dps": TRUE_BIAS_DPS, "misalignment": TRUE_MISALIGNMENT,
             "sensitivity_counts_per_dps": s_true, "bias_counts": b_true}
    return CalibBench(seeds, rate_hz, protocol, proto.rates_dps, setup, truth, dict(TARGETS), tuple(out), sim_s,
                      tuple(notes))


def _method(description, errors, fit_s, note="", expected=None) -> MethodResult:
    if not errors:
        return MethodResult(description, (), {}, {}, {k: None for k in TARGETS}, fit_s, note, expected or {})
    rms, worst, met = summarize(errors)
    return MethodResult(description, tuple(errors), rms, worst, met, fit_s, note, expected or {})


def format_result(r: CalibBench, text_table) -> str:
    out = ["Quetzal bench calib: gyro calibration on simulated rate-table runs, against the known truth",
           f"  {r.setup}",
           "  error = of the calibrated output (docs/benchmarks.md); worst and RMS over seeds and axes;",
           "  expected rms = what the fit's own standard errors predict (the floor of this protocol for the model)"]
    for c in r.configs:
        out += ["", f"{c.name}: {c.description}"]
        rows = []
        for key, unit in UNITS.items():
            for name, m in c.methods.items():
                if not m.errors:
                    rows.append([key.rsplit("_", 1)[0], name, "-", "-", "-", f"{r.targets[key]:g} {unit}", "not run"])
                    continue
                expected = f"{m.expected[key]:.4f}" if m.expected else "-"
                rows.append([key.rsplit("_", 1)[0], name, f"{m.worst[key]:.4f}", f"{m.rms[key]:.4f}", expected,
                             f"{r.targets[key]:g} {unit}", "met" if m.met[key] else "NOT met"])
        out.append(text_table(["metric", "method", "worst", "rms", "expected rms", "target", "verdict"], rows))
    out += ["", "methods:"] + [f"  {k}: {m.description}" + (f" [{m.note}]" if m.note else "")
                               for k, m in r.configs[0].methods.items()]
    out += [f"  wall time: simulation {r.sim_s:.1f} s; fits "
            + ", ".join(f"{k} {sum(c.methods[k].fit_s for c in r.configs):.2f} s" for k in r.configs[0].methods)]
    out += [f"note: {n}" for n in r.notes if n]
    return "\n".join(out)
