"""``quetzal bench attitude``: Quetzal's estimator against VQF, Fusion and the paper's method on BROAD.

Every BROAD trial in a folder, every method on the same samples in the same run; per trial and on
average: inclination RMSE, heading RMSE after removing a constant heading offset, heading drift over
the motion phase (metrics in :mod:`quetzal.bench.broad`) and the cost of each method's one batch call
in ns per sample (time.perf_counter around the call, best of ``repeats``; Fusion has no batch call,
so its figure is the cost of a Python loop over ``update_no_magnetometer``).

Data: BROAD, D. Laidig, M. Caruso, A. Cereatti, T. Seel, Data 6(7):72, 2021,
doi:10.3390/data6070072, CC BY 4.0.

Frames: ours is body-to-NED (brought to ENU by a fixed half turn); VQF's ``quat6D`` is
sensor-to-earth with z up; Fusion's quaternion is sensor-to-earth and set to ENU (in imufusion
1.3.3 ``AhrsSettings(convention=...)`` is ignored, so the attribute is set after construction). The
6D heading is arbitrary in all of them; the heading metrics remove a constant offset first.
"""

from __future__ import annotations

import math
import platform
import time
from dataclasses import dataclass

import numpy as np

from quetzal.bench import broad
from quetzal.calib.latency import latency_setting

G_STD = 9.80665  # m/s^2 per g, for Fusion's accelerometer unit
PAPER_LOW_HZ = 10.0
TARGETS = {"mean inclination RMSE <= 0.60 deg": 0.60, "every trial's inclination RMSE <= 1.5 deg": 1.5,
           "mean |heading drift| <= 5 deg": 5.0, "cost <= 0.3x VQF's batch call": 0.3}
METHODS = {
    "quetzal": "Quetzal, default settings (attitude.estimate(method='quetzal'): one qz_batch_ahrs call)",
    "quetzal_delay": "Quetzal, latency_s = the trial's delay measured against the optical reference minus half "
                     "a sample (calibrated with the reference: what latency compensation buys when the delay is known)",
    "vqf": "VQF 6D, defaults (VQF(Ts).updateBatch(gyr, acc)['quat6D'])",
    "fusion": "Fusion (imufusion), AhrsSettings defaults at the data rate, ENU; "
              "a Python loop of update_no_magnetometer",
    "paper": "the paper's RK4 Euler integrator, gyro only, at the data rate (started at the accelerometer's tilt)",
    "paper_10hz": "the same at 10 Hz: gyro averaged over each 0.1 s block, its attitude held until the next block",
}
LABELS = {"quetzal": "quetzal", "quetzal_delay": "quetzal+delay*", "vqf": "vqf", "fusion": "fusion",
          "paper": "paper", "paper_10hz": "paper 10Hz"}


@dataclass(frozen=True)
class MethodResult:
    errors: broad.Errors
    cost_ns: float  # per input sample (for paper_10hz: per 10 Hz sample)


@dataclass(frozen=True)
class TrialResult:
    name: str
    samples: int
    rate_hz: float
    motion_s: float       # length of the motion phase
    occluded_pct: float   # motion-phase samples without a reference
    delay_ms: float       # |gyro| against the reference's rate, positive when the IMU is late
    latency_ms: float     # the latency_s given to quetzal_delay
    methods: dict         # key of METHODS -> MethodResult, or None when the method could not run


@dataclass(frozen=True)
class Target:
    method: str
    name: str
    limit: float
    value: float | None
    met: bool | None      # None: could not be evaluated


@dataclass(frozen=True)
class AttitudeBench:
    machine: str
    versions: str
    data: str
    repeats: int
    methods: dict         # key -> description
    trials: tuple
    mean: dict            # key -> {inclination_rmse_deg, heading_rmse_deg, abs_heading_drift_deg, cost_ns}
    targets: tuple
    notes: tuple


# ---- the methods: each returns (sensor-to-ENU quaternions (N, 4), ns per sample) -------------

def _best(make_call, repeats: int, per: int):
    """Runs make_call() (setup, untimed) then the call it returns, ``repeats`` times; the fastest."""
    best, out = math.inf, None
    for _ in range(repeats):
        call = make_call()
        t0 = time.perf_counter()
        out = call()
        best = min(best, time.perf_counter() - t0)
    return out, best * 1e9 / max(per, 1)


def run_quetzal(trial: broad.Trial, repeats: int, latency_s: float = 0.0):
    from quetzal import attitude

    # float32 in, as the estimator computes: estimate() then hands the arrays to C without a copy.
    gyr, acc = (np.ascontiguousarray(a, dtype=np.float32) for a in (trial.gyr, trial.acc))
    q, ns = _best(lambda: lambda: attitude.estimate(gyr, acc, trial.rate_hz, method="quetzal", latency_s=latency_s),
                  repeats, len(gyr))
    return broad.ned_to_enu(q), ns


def run_vqf(trial: broad.Trial, repeats: int):
    import vqf

    gyr, acc = np.ascontiguousarray(trial.gyr), np.ascontiguousarray(trial.acc)
    # The default is the untimed setup: a fresh filter each time make_call() builds the timed call.
    out, ns = _best(lambda: (lambda f=vqf.VQF(1.0 / trial.rate_hz): f.updateBatch(gyr, acc)), repeats, len(gyr))  # noqa: B008
    return np.asarray(out["quat6D"], dtype=float), ns


def run_fusion(trial: broad.Trial, repeats: int):
    import imufusion

    gyr, acc = np.degrees(trial.gyr), trial.acc / G_STD  # Fusion wants deg/s and g
    n = len(gyr)

    def make():
        ahrs = imufusion.Ahrs()
        s = imufusion.AhrsSettings()
        s.sample_rate = trial.rate_hz            # the data's rate, not a tuning: its timeouts count samples
        s.convention = imufusion.CONVENTION_ENU  # after construction: the constructor ignores it (1.3.3)
        ahrs.set_settings(s)
        ahrs.set_sample_period(1.0 / trial.rate_hz)
        q = np.empty((n, 4))

        def loop():
            update, get = ahrs.update_no_magnetometer, ahrs.get_quaternion
            for k in range(n):
                update(gyr[k], acc[k])
                q[k] = get()
            return q
        return loop

    return _best(make, repeats, n)


def initial_euler(trial: broad.Trial, seconds: float = 0.5):
    """(psi, theta, phi) of body-to-NED from the mean specific force over the first ``seconds`` (the
    trials start at rest), yaw 0: the paper's vehicle starts level on the ground; a BROAD sensor starts
    at an arbitrary tilt, which without this would count as error of the integrator."""
    f = trial.acc[: max(1, int(seconds * trial.rate_hz))].mean(axis=0)
    # At rest f = R^T (0, 0, -g) = g (sin theta, -cos theta sin phi, -cos theta cos phi).
    theta = math.atan2(f[0], math.hypot(f[1], f[2]))
    limit = math.pi / 2 - 1e-3
    return 0.0, min(max(theta, -limit), limit), math.atan2(-f[1], -f[2])


def run_paper(trial: broad.Trial, repeats: int, low_rate_hz: float | None = None):
    from quetzal import attitude, kinematics

    init = initial_euler(trial)
    settings = dict(initial=init, on_singular="hold")  # fast trials pass 90 deg of pitch: carry on
    if low_rate_hz is None:
        gyr, rate = trial.gyr, trial.rate_hz
    else:
        gyr, last = broad.block_means(trial.gyr, trial.rate_hz, low_rate_hz)
        rate = low_rate_hz
    q, ns = _best(lambda: lambda: attitude.estimate(gyr, None, rate, method="paper", **settings), repeats, len(gyr))
    if low_rate_hz is not None:
        q = broad.hold(q, last, len(trial.gyr), kinematics.euler_to_quat(*init))
    return broad.ned_to_enu(q), ns


# ---- the bench -------------------------------------------------------------------------------

def machine() -> str:
    from quetzal.bench.sim import machine as sim_machine

    return sim_machine()


def _versions() -> str:
    from importlib import metadata

    parts = [f"python {platform.python_version()}", f"numpy {np.__version__}"]
    for pkg in ("vqf", "imufusion"):
        try:
            parts.append(f"{pkg} {metadata.version(pkg)}")
        except metadata.PackageNotFoundError:
            parts.append(f"{pkg} not installed")
    return ", ".join(parts)


def _peers(notes: list) -> set:
    available = set(METHODS) - {"vqf", "fusion"}
    for key, module, pip in (("vqf", "vqf", "vqf"), ("fusion", "imufusion", "imufusion")):
        try:
            __import__(module)
            available.add(key)
        except ImportError as exc:
            notes.append(f"{module} is not importable ({exc}): its rows are skipped (pip install {pip})")
    return available


def run_trial(trial: broad.Trial, repeats: int, available: set, notes: list) -> TrialResult:
    try:
        delay_s = broad.measure_delay(trial.gyr, trial.quat, trial.rate_hz)
    except broad.BroadError as exc:
        delay_s = math.nan
        available = available - {"quetzal_delay"}
        notes.append(f"{trial.name}: {exc}; the latency row is skipped")
    # Our estimator integrates sample k as the mean rate over the interval ending at it, which already
    # lags the instantaneous rate by half a sample; only the rest is latency to predict away.
    latency_s = latency_setting(delay_s, trial.rate_hz) if math.isfinite(delay_s) else math.nan
    runners = {"quetzal": lambda: run_quetzal(trial, repeats),
               "quetzal_delay": lambda: run_quetzal(trial, repeats, latency_s),
               "vqf": lambda: run_vqf(trial, repeats), "fusion": lambda: run_fusion(trial, repeats),
               "paper": lambda: run_paper(trial, repeats),
               "paper_10hz": lambda: run_paper(trial, repeats, PAPER_LOW_HZ)}
    results = {}
    for key in METHODS:
        results[key] = None
        if key not in available:
            continue
        try:
            q, ns = runners[key]()
            results[key] = MethodResult(broad.errors(q, trial.quat, trial.movement), ns)
        except Exception as exc:  # one method failing must not hide the others' figures
            text = str(exc).strip().splitlines()
            notes.append(f"{trial.name}: {key} failed: {type(exc).__name__}: {text[0] if text else ''}")
    occluded = trial.movement & ~np.isfinite(trial.quat).all(axis=1)
    return TrialResult(trial.name, len(trial.gyr), trial.rate_hz, float(trial.movement.sum() / trial.rate_hz),
                       float(100.0 * occluded.sum() / trial.movement.sum()), delay_s * 1e3, latency_s * 1e3, results)


def _mean(trials, key: str) -> dict | None:
    rows = [t.methods[key] for t in trials]
    if not rows or any(r is None for r in rows):
        return None
    e = [r.errors for r in rows]
    return {"inclination_rmse_deg": float(np.mean([x.inclination_rmse_deg for x in e])),
            "heading_rmse_deg": float(np.mean([x.heading_rmse_deg for x in e])),
            "abs_heading_drift_deg": float(np.mean([abs(x.heading_drift_deg) for x in e])),
            "cost_ns": float(np.mean([r.cost_ns for r in rows]))}


def _targets(trials, mean: dict) -> tuple:
    out = []
    vqf_cost = mean["vqf"]["cost_ns"] if mean.get("vqf") else None
    for key in ("quetzal", "quetzal_delay"):
        m = mean.get(key)
        worst = max(t.methods[key].errors.inclination_rmse_deg for t in trials) if m else None
        values = [m and m["inclination_rmse_deg"], worst, m and m["abs_heading_drift_deg"],
                  m["cost_ns"] / vqf_cost if m and vqf_cost else None]
        for (name, limit), value in zip(TARGETS.items(), values):
            met = None if value is None or not math.isfinite(value) else bool(value <= limit)
            out.append(Target(key, name, limit, value, met))
    return tuple(out)


def run(trials, repeats: int = 3, data: str = "", progress=None) -> AttitudeBench:
    """The bench over loaded :class:`broad.Trial` s; ``progress(text)`` is told of each trial."""
    notes: list[str] = []
    available = _peers(notes)
    results = []
    for i, trial in enumerate(trials):
        if progress:
            progress(f"trial {i + 1}/{len(trials)}: {trial.name}")
        results.append(run_trial(trial, repeats, available, notes))
    mean = {key: _mean(results, key) for key in METHODS}
    return AttitudeBench(machine(), _versions(), data, repeats, dict(METHODS), tuple(results), mean,
                         _targets(results, mean), tuple(notes))
