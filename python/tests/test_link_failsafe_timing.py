"""The two link failsafes, timed in the firmware's own time through the SITL engine (the same
measurement `quetzal bench link` prints): each stops every ESC in the first tick past its timeout,
counted from the tick that received the last frame (issue 15's targets)."""

import pytest

pytest.importorskip("pymavlink")

from quetzal.bench import link  # noqa: E402


@pytest.mark.parametrize("rate_hz", [10.0, 1000.0])
@pytest.mark.parametrize("stream, timeout_s", [(True, 0.5), (False, 3.0)], ids=["pilot stream", "ground station"])
def test_each_failsafe_stops_the_motors_one_tick_after_its_timeout(rate_hz, stream, timeout_s):
    r = link.failsafe(rate_hz, stream)
    assert r.timeout_s == pytest.approx(timeout_s)
    tick = 1.0 / rate_hz
    assert r.to_stop_s == pytest.approx(timeout_s + tick, abs=1e-6), r  # the first tick past it
