"""The UI's text pictures: the horizon against the geometry of a pilot's view, bars, lines."""

import math

from quetzal.gcs import render
from quetzal.link.quality import LinkQuality


def ground_cells(rows, col):
    return sum(r[col] == render.GROUND for r in rows)


def test_level_horizon_splits_the_frame_in_half():
    rows = render.horizon(0.0, 0.0, width=21, height=9)
    assert len(rows) == 9 and all(len(r) == 21 for r in rows)
    assert all(set(r) <= {render.SKY} for r in rows[:4])
    assert all(set(r.replace(render.CENTRE, render.GROUND)) == {render.GROUND} for r in rows[5:])


def test_rolling_right_raises_the_horizon_on_the_right():
    rows = render.horizon(math.radians(20), 0.0)
    assert ground_cells(rows, -1) > ground_cells(rows, 0)
    mirrored = render.horizon(math.radians(-20), 0.0)
    assert [r[::-1] for r in mirrored] == rows


def test_nose_up_sinks_the_horizon_by_the_scaled_amount():
    level = sum(r.count(render.GROUND) for r in render.horizon(0.0, 0.0, height=9))
    # pitch_full moves the horizon from the centre to the edge: half of it moves two of four rows.
    rows = render.horizon(0.0, math.radians(15), height=9, pitch_full=math.radians(30))
    up = sum(r.count(render.GROUND) for r in rows)
    assert level - up == 2 * 21


def test_bar_clamps_and_fills():
    assert render.bar(0.5, 10) == "█" * 5 + "·" * 5
    assert render.bar(2.0, 4) == "████" and render.bar(-1, 4) == "····" and render.bar(float("nan"), 4) == "····"


def test_pulse_bars_show_duty_of_the_20_ms_period():
    lines = render.pulse_bars([1000, 1500, 2000, 1520])
    assert lines[1].startswith("M2 1500 us  7.50 %") and lines[3].startswith("M4 1520 us  7.60 %")


def test_link_line_says_lost_after_the_heartbeat_stops():
    q = LinkQuality(received=10, lost=0, loss_pct=0.0, rx_bytes_per_s=0, rx_hz=0, heartbeat_age_s=4.0)
    assert "LINK LOST (no heartbeat for 4.0 s)" in render.link_line("udp:x:1", (1, 1), False, q, 3.0, None)
    q = LinkQuality(received=10, lost=1, loss_pct=9.1, rx_bytes_per_s=2000, rx_hz=50, heartbeat_age_s=0.2)
    line = render.link_line("udp:x:1", (1, 1), True, q, 3.0, "a.tlog")
    assert "ARMED" in line and "loss 9.1 %" in line and "REC a.tlog" in line
