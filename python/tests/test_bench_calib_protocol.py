"""The bench's rate-table protocols: off the ADC rails, held by the simulated table, and their bias floor."""

import math

import numpy as np
import pytest

from quetzal import sim
from quetzal.bench import calib, calib_protocol
from quetzal.calib import find_plateaus

# The paper's chain as docs/sensors.md gives it, written out here rather than taken from the bench.
ZERO_V, SENS_V_PER_DPS, VREF_V, FULL_SCALE = 1.35, 0.002, 3.3, 1023


def _counts(reading_dps):
    return (ZERO_V + SENS_V_PER_DPS * np.asarray(reading_dps)) / VREF_V * FULL_SCALE


@pytest.mark.parametrize("name", sorted(calib_protocol.PROTOCOLS))
def test_no_plateau_of_any_mounting_comes_near_an_adc_rail(name):
    proto = calib_protocol.PROTOCOLS[name]
    m = np.eye(3) + np.array(calib.TRUE_MISALIGNMENT) * (1 - np.eye(3))
    run_s = calib_protocol.PLATEAU_S * len(proto.rates_dps)
    # Allowance on any single sample: 5 sigma of the 1 deg/s white noise at 400 Hz and 5 sigma of the
    # bias walk over a whole run (0.005 deg/s/sqrt(s)), plus a count of rounding.
    allowance = _counts(5 * 0.05 * math.sqrt(400) + 5 * 0.005 * math.sqrt(run_s)) - _counts(0) + 1
    low, high = np.inf, -np.inf
    for axis in range(3):
        for sign in (1, -1):
            for rate in proto.rates_dps:
                omega = np.zeros(3)
                omega[axis] = sign * rate
                counts = _counts(np.array(calib.TRUE_SCALE) * (m @ omega) + np.array(calib.TRUE_BIAS_DPS))
                low, high = min(low, counts.min()), max(high, counts.max())
    assert low - allowance > 0 and high + allowance < FULL_SCALE, (low, high, allowance)
    if name == "recommended":
        # 600 deg/s on the 0.627 z scale with its 9 deg/s bias is about 180 counts above 0, far from either rail.
        assert low > 150 and high < FULL_SCALE - 300


def test_the_recommended_protocol_turns_each_rate_both_ways_with_rest_between():
    rates = calib_protocol.PROTOCOLS["recommended"].rates_dps
    assert rates[0] == 0 and rates[-1] == 0 and all(rates[i] == 0 for i in range(0, len(rates), 2))
    turning = rates[1::2]
    assert all(r != 0 for r in turning) and sorted(turning) == sorted(-r for r in turning)
    assert max(turning) == 600  # inside a quadrotor's flight envelope (docs/calibration.md)


def test_the_simulated_table_holds_the_top_rate_and_the_plateau_finder_keeps_most_of_it():
    top = max(calib_protocol.PROTOCOLS["recommended"].rates_dps)
    data = calib.scenario("z", 3)
    data["scenario"]["duration_s"] = 40.0
    data["mount"]["profile"] = [{"t_s": 0.0, "rate_dps": 0.0}, {"t_s": 5.0, "rate_dps": top},
                                {"t_s": 35.0, "rate_dps": 0.0}]
    sc = sim.parse_scenario(data, "test")
    log = sim.run(sc)
    # The table's PI zero cancels the motor's pole (sim/src/qs_params.c): a first-order loop of 0.15 s, as
    # long as the motor voltage stays off the 12 V supply (600 deg/s needs 5.3 V; a saturated motor rises slower).
    after = (log.t > 5.0) & (log.t < 6.5)
    want = top * (1 - np.exp(-(log.t[after] - 5.0) / 0.15))
    np.testing.assert_allclose(np.degrees(log.table_rate[after]), want, atol=0.01 * top)
    turning = [p for p in find_plateaus(calib.record_from_log(log, sc, "test")) if p.kind == "z"]
    assert len(turning) == 1
    p = turning[0]
    # Within the finder's 0.2 deg/s tolerance 0.15 ln(600 / 0.2) = 1.2 s after the step, then its 0.5 s margin.
    assert 5.0 + 1.2 + 0.5 <= p.t_start_s < 5.0 + 2.5 and p.t_end_s == pytest.approx(35.0 - 0.5, abs=0.01)
    assert p.ref_dps[2] == pytest.approx(top, abs=1e-3) and not p.saturated


def test_the_turn_on_bias_floor_is_the_kalman_steady_state_of_a_walk_in_white_noise():
    # q n with q = 0.005 deg/s/sqrt(s) and n = 0.684 count per 400 Hz sample in deg/s/sqrt(Hz) of reading,
    # plus q^2 over the 0.5 s margin, over the scale and sqrt(6) runs.
    n = 0.684 / (1023 / 3.3 * 0.002) / 20.0
    want = math.sqrt(0.005 * n + 0.005**2 * 0.5) / np.array(calib.TRUE_SCALE) / math.sqrt(6)
    np.testing.assert_allclose(calib_protocol.turn_on_bias_floor_dps(), want, rtol=2e-3)
    # The largest |error| of 24 terms (8 seeds x 3 axes), against seeded draws.
    worst = np.abs(np.random.default_rng(5).standard_normal((20000, 24))).max(axis=1)
    for prob in (0.5, 0.95):
        assert calib_protocol.worst_of(24, 1.0, prob) == pytest.approx(np.quantile(worst, prob), rel=0.02)
