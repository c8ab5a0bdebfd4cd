"""Board level calibration in the lockstep simulator: the tethered hover of issue 7 with the nominal
accelerometer, level-calibrated at rest first (qz_vehicle_level_offsets), against the same hover without."""

import numpy as np
import pytest

from quetzal import sim
from quetzal.bench import control as C
from quetzal.sim.schema import ScenarioError

ESC = C.ESC_CASES["PWM 400 Hz"]
TETHER = {"kind": "tether", "tether_length_m": 1.0}


@pytest.fixture(scope="module")
def rest():
    sc = C._scenario(ESC, [], TETHER, C.LEVEL_REST_S, fly=False)
    return sc, sim.run(sc)


def test_the_replay_is_the_lockstep_firmware(rest):
    sc, log = rest
    # The calibration reads a QzVehicle fed the logged counts; its estimate is the run's, bit for bit.
    from quetzal.core import ffi, lib
    from quetzal.sim import structs

    v, out, inp = ffi.new("QzVehicle *"), ffi.new("QzVehicleOutputs *"), ffi.new("QzVehicleInputs *")
    assert lib.qz_vehicle_init(v, ffi.new("QzVehicleSettings *", structs.firmware_settings(sc))) == lib.QZ_OK
    inp.link_ok, inp.battery_v = True, float("nan")
    n = 2001
    for t, g, a in zip(log.t[:n], log.gyro_raw[:n], log.acc_raw[:n]):
        inp.time_us, inp.gyro_counts, inp.acc_counts = int(round(t * 1e6)), g.tolist(), a.tolist()
        lib.qz_step(v, inp, out)
    q = out.estimate.q
    assert [q.w, q.x, q.y, q.z] == pytest.approx(log.q_est[n - 1].tolist(), abs=0.0)


def test_offsets_are_the_tilt_of_the_mean_specific_force(rest):
    sc, log = rest
    roll, pitch = C.level_offsets(sc, log)
    # Independent of the estimator: the last 10 s of accelerometer counts through the nominal chain
    # (1.65 V at 0, 0.3 V per g, 10 bits of 3.3 V), averaged, and the tilt of that vector.
    counts = np.asarray(log.acc_raw, float)[np.asarray(log.t) >= log.t[-1] - 10.0]
    f = ((counts * 3.3 / 1023.0 - 1.65) / (0.3 / 9.80665)).mean(axis=0)
    want_roll, want_pitch = np.arctan2(-f[1], -f[2]), np.arctan2(f[0], np.hypot(f[1], f[2]))
    assert abs(np.degrees(want_roll)) + abs(np.degrees(want_pitch)) > 1.0  # the offset there is to remove
    # The estimate at one instant wanders about the mean with the gyro's noise and bias walk.
    assert np.degrees([roll - want_roll, pitch - want_pitch]) == pytest.approx([0.0, 0.0], abs=0.3)


def test_level_calibrated_hover_meets_issue_7(rest):
    sc, log = rest
    level = list(C.level_offsets(sc, log))
    plain, levelled = C.hover("plain", ESC), C.hover("levelled", ESC, level_rad=level)
    assert plain.tilt_rms_deg > 1.0  # the nominal accelerometer's offset, held level by the loop
    assert levelled.tilt_rms_deg <= C.TARGETS["hover_rms_deg"]
    assert levelled.tilt_rms_deg < 0.7 * plain.tilt_rms_deg


def test_level_rad_out_of_range_is_one_line():
    with pytest.raises(ScenarioError, match="level_rad"):
        C._scenario(ESC, [], TETHER, 1.0, fly=False, firmware={"level_rad": [0.5, 0.0]})
