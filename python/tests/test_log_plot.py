"""`quetzal log plot`: a tlog written here by hand (pymavlink packs, the 8-byte times are ours)."""

import struct

import numpy as np
import pytest
from fake_vehicle import VehicleLink, eventually, ml

from quetzal.cli import main
from quetzal.log.tlog import TlogError, read_tlog

T0 = 1_700_000_000.0


class _Sink:
    def write(self, buf):
        pass


def write_tlog(path, lose_seq_at=(), gap_at=None):
    """10 s at 10 Hz: attitude ramps, motors step, battery sags; armed from 2 s to 8 s."""
    mav = ml.MAVLink(_Sink(), srcSystem=1, srcComponent=1)
    out = bytearray()

    def put(t, msg):
        buf = msg.pack(mav)
        mav.seq = (mav.seq + 1) % 256
        out.extend(struct.pack(">Q", int((T0 + t) * 1e6)) + buf)

    for k in range(100):
        t = 0.1 * k
        if k in lose_seq_at:
            mav.seq = (mav.seq + 1) % 256             # a packet numbered but lost
        if gap_at and gap_at[0] <= t < gap_at[1]:
            continue
        armed = 2.0 <= t < 8.0
        if k % 10 == 0:
            put(t, ml.MAVLink_heartbeat_message(ml.MAV_TYPE_QUADROTOR, ml.MAV_AUTOPILOT_GENERIC,
                                                ml.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0, 0, 4, 3))
        put(t, ml.MAVLink_attitude_message(int(t * 1000), 0.01 * k, -0.005 * k, 0.0, 0, 0, 0))
        pulse = 1300 if armed else 1000
        put(t, ml.MAVLink_servo_output_raw_message(int(t * 1e6), 0, pulse, pulse, pulse, pulse, 0, 0, 0, 0))
        put(t, ml.MAVLink_battery_status_message(0, 0, 1, 2500, [4000, 4000, 4000 - k] + [65535] * 7,
                                                  1000, -1, -1, 90))
        if k == 20:
            put(t, ml.MAVLink_statustext_message(ml.MAV_SEVERITY_INFO, b"Armed by ground"))
    path.write_bytes(bytes(out))


def test_arrays_and_events_come_back_from_the_file(tmp_path):
    f = tmp_path / "a.tlog"
    write_tlog(f, lose_seq_at=(30, 31, 60))
    d = read_tlog(f)
    assert d.start_unix_s == pytest.approx(T0)
    assert len(d.attitude_t) == 100 and d.duration_s == pytest.approx(9.9)
    assert np.allclose(d.attitude_deg[:, 0], np.degrees(0.01 * np.arange(100)), atol=1e-4)
    assert np.all(d.esc_us[(d.esc_t >= 2.0) & (d.esc_t < 7.95)] == 1300)
    assert d.battery_v[0] == pytest.approx(12.0) and d.battery_v[-1] == pytest.approx(11.901)
    assert d.battery_a[0] == pytest.approx(10.0)
    assert list(d.loss_n) == [1, 1, 1]                 # one gap before each of k = 30, 31, 60
    kinds = [(round(t, 1), kind) for t, kind, _ in d.events]
    assert (2.0, "arm") in kinds and (8.0, "disarm") in kinds and (2.0, "text") in kinds


def test_a_heartbeat_gap_is_a_link_event(tmp_path):
    f = tmp_path / "gap.tlog"
    write_tlog(f, gap_at=(4.05, 7.05))
    link = [(t, text) for t, kind, text in read_tlog(f).events if kind == "link"]
    assert len(link) == 1 and link[0][0] == pytest.approx(4.0) and "no heartbeat for 4.0 s" in link[0][1]


def test_cli_writes_four_plots(tmp_path, capsys):
    f = tmp_path / "a.tlog"
    write_tlog(f)
    assert main(["log", "plot", str(f), "--out", str(tmp_path / "plots")]) == 0
    for name in ("attitude.png", "esc.png", "battery.png", "link.png"):
        assert (tmp_path / "plots" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "100 ATTITUDE" in capsys.readouterr().out


@pytest.mark.parametrize("content, words", [(b"", "the file is empty"),
                                            (bytes(range(256)) * 8, "no MAVLink packets")])
def test_empty_or_malformed_files_are_one_line_errors(tmp_path, capsys, content, words):
    f = tmp_path / "bad.tlog"
    f.write_bytes(content)
    assert main(["log", "plot", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1
    with pytest.raises(TlogError):
        read_tlog(f)


def test_a_missing_file_is_a_one_line_error(tmp_path, capsys):
    assert main(["log", "plot", str(tmp_path / "none.tlog")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_a_recorded_session_plots(tmp_path):
    f = tmp_path / "live.tlog"
    with VehicleLink(link_kw={"tlog": f}) as (vehicle, link):
        link.wait_heartbeat(3.0)
        assert eventually(lambda: link.quality().rates_hz.get("ATTITUDE", 0) > 0)
        assert eventually(lambda: f.stat().st_size > 2000)
    d = read_tlog(f)
    assert len(d.attitude_t) > 0 and len(d.esc_t) > 0
    assert main(["log", "plot", str(f), "--out", str(tmp_path / "p")]) == 0
