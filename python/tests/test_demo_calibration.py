"""`make calibrated-demo`'s chain on the simulator: the rate table about x, y and z and six
accelerometer rest positions (``quetzal sim --set`` variants of scenarios/paper-rate-table.toml),
``quetzal calibrate gyro --model paper``, ``quetzal calibrate acc``, ``quetzal params --acc``.

Checked against what is known independently of the code: the simulated gyros carry the paper's
fits (1.10)-(1.12) (docs/sensors.md), so the paper model must return them to within the 10-bit
ADC's quantisation; and a calibrated vehicle at rest on a tilted mount must estimate the tilt
that the mount imposes.
"""

import json
import math

import numpy as np
import pytest

from quetzal.cli import main
from quetzal.sim.log import Log

PAPER_M = (0.64, 0.63, 0.627)      # (1.10)-(1.12): reading = m * rate + b, deg/s
PAPER_B = (0.273, -0.090, 9.045)
# The nominal chain of docs/sensors.md: reading = C * counts - Z (3.3 V / 1023 counts / 2 mV per deg/s).
C = 3.3 / 1023 / 0.002             # deg/s of reading per count
Z = 1.35 / 0.002                   # deg/s of reading at 0 counts
GYRO_NOISE = 0.05                  # deg/s/sqrt(Hz), the simulator's default gyro
GYRO_RW = 0.005                    # deg/s/sqrt(s), its bias random walk
RATE_TABLE_S = 110.0               # the paper's profile, 10 s per plateau
REST = ("x", "-x", "y", "-y", "z", "-z")
# As the Makefile's ACC_REST: 10 s still, logged at the 1 kHz of the flight firmware.
ACC_REST = ["--set", "mount.profile=[{t_s = 0.0, rate_dps = 0.0}]", "--set", "scenario.duration_s=10",
            "--set", "firmware.rate_hz=1000", "--set", "scenario.log_rate_hz=100"]
TILTED = "[0.25, -0.15, -1.0]"     # body axis held up: a 16.3 deg tilt in roll and pitch


def quetzal(*argv):
    assert main([str(a) for a in argv]) == 0, argv


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    out = tmp_path_factory.mktemp("calibrated")
    for a in "xyz":
        quetzal("sim", "paper-rate-table", "--set", f"mount.table_axis_body={a}", "--out", out / f"rt-{a}",
                "--no-plots")
    for a in REST:
        quetzal("sim", "paper-rate-table", "--set", f"mount.table_axis_body={a}", *ACC_REST,
                "--out", out / f"rest{a}", "--no-plots")
    quetzal("calibrate", "gyro", *(out / f"rt-{a}" / "log.npz" for a in "xyz"), "--model", "paper",
            "--out", out / "gyro.json")
    quetzal("calibrate", "acc", *(out / f"rest{a}" / "log.npz" for a in REST), "--model", "full",
            "--out", out / "acc.json")
    quetzal("params", out / "gyro.json", "--acc", out / "acc.json", "--out", out / "params.json")
    quetzal("params", out / "gyro.json", "--out", out / "gyro-only.json")
    return out


def line_fit_bounds(rates, per_point):
    """Largest slope and intercept errors of a least-squares line when each point is off by up to per_point."""
    x = np.asarray(rates, float)
    c = (x - x.mean()) / np.sum((x - x.mean()) ** 2)  # slope = c . y
    d = 1 / len(x) - x.mean() * c                    # intercept = d . y
    return np.sum(np.abs(c)) * per_point, np.sum(np.abs(d)) * per_point


def test_paper_fits_of_the_three_axes_return_the_simulated_gyro(chain):
    doc = json.loads((chain / "gyro.json").read_text())
    assert doc["calibrated_axes"] == "xyz" and doc["raw_unit"] == "counts"
    # Each plateau mean is off by at most half a count (a mean of rounded values: the 10 Hz noise of
    # 0.16 deg/s is a tenth of a count and does not dither), plus 4 sigma of the white noise on a mean of
    # 80 samples and 3 sigma of the bias random walk over the run, in counts.
    n = 80
    per_point = 0.5 + (4 * GYRO_NOISE * math.sqrt(10.0 / n) + 3 * GYRO_RW * math.sqrt(RATE_TABLE_S)) / C
    for i, fit in enumerate(doc["paper_fit"]):
        axis = fit["axis"]
        points = [p for p in doc["plateaus"] if p["used"] and p["kind"] in ("rest", axis)]
        assert len(points) == fit["points"] == 13 and min(p["samples"] for p in points) >= n
        dm, db = line_fit_bounds([p["ref_dps"][i] for p in points], per_point)
        m, b = C * fit["m"], C * fit["b"] - Z  # counts -> the reading's deg/s
        assert abs(m - PAPER_M[i]) <= C * dm, (axis, m)
        assert abs(b - PAPER_B[i]) <= C * db, (axis, b)
    params = json.loads((chain / "params.json").read_text())
    assert params["calibrated_axes"] == "xyz" and "acc" in params["firmware"]


def down_in_body(q):
    """The world's down (NED z) in body components, (N, 3), for body-to-world quaternions [w, x, y, z]."""
    w, x, y, z = np.asarray(q).T
    return np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=1)


def rest_error_deg(chain, params):
    """The angle between the estimated and the true down over 15-25 s of rest on a tilted table, with the
    firmware of the STABILIZED stand test (1 kHz, the gyro + accelerometer estimator) and ``params``."""
    out = chain / f"rest-{params}"
    mount = f"{{kind = 'rate_table', table_axis_body = {TILTED}, profile = [{{t_s = 0.0, rate_dps = 0.0}}]}}"
    quetzal("sim", "stand-stabilized", "--params", chain / params, "--set", f"mount={mount}",
            "--set", "script=[]", "--set", "scenario.duration_s=25", "--out", out, "--no-plots")
    log = Log.load(out / "log.npz")
    on = log.t >= 15.0
    true, est = down_in_body(log.q)[on].mean(axis=0), down_in_body(log.q_est)[on].mean(axis=0)
    axis = -np.array(json.loads(TILTED))
    assert true @ axis / np.linalg.norm(axis) == pytest.approx(1.0, abs=1e-6)  # the table holds the axis up
    return math.degrees(math.acos(np.clip(true @ est / np.linalg.norm(true) / np.linalg.norm(est), -1, 1)))


def test_the_calibrated_vehicle_at_rest_estimates_the_true_tilt(chain):
    # At rest after 15 s (five accelerometer time constants of 3 s, the gyro bias learnt at rest), the
    # 10 s mean of the estimate errs by: the gyro's white noise through the filter, about
    # 0.05 deg/s/sqrt(Hz) * sqrt(3 s / 2) = 0.06 deg, averaged over ~2 filter times, 4 sigma 0.2 deg;
    # the bias random walk and what is left of the bias, under 0.05 deg; and the accelerometer
    # calibration, whose fit residual is a few mm/s^2 (0.02 deg). 0.3 deg holds them all.
    bound = 0.3
    assert rest_error_deg(chain, "params.json") < bound
    # Without the accelerometer calibration the simulated sensor's bias (0.12, -0.09 m/s^2, about
    # 0.9 deg of tilt) is in the estimate, so the same check must fail.
    assert rest_error_deg(chain, "gyro-only.json") > 2 * bound
