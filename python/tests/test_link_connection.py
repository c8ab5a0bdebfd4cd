"""The Link against a fake vehicle on loopback UDP: heartbeats both ways, quality, tlog, signing."""

import struct

import pytest
from fake_vehicle import VehicleLink, eventually, free_udp_port, ml
from pymavlink import mavutil

from quetzal.link import LinkError, LinkTimeout, commands, open_link, read_key_file


def test_the_ground_heartbeat_is_a_gcs_heartbeat():
    with VehicleLink(link_kw={"heartbeat_hz": 20}) as (vehicle, link):
        assert vehicle.wait_for(lambda: len(vehicle.gcs_heartbeats) >= 2)
        hb = vehicle.gcs_heartbeats[0]
        assert hb.type == ml.MAV_TYPE_GCS
        assert hb.autopilot == ml.MAV_AUTOPILOT_INVALID
        assert (hb.get_srcSystem(), hb.get_srcComponent()) == (255, 190)


def test_wait_heartbeat_finds_the_vehicle_and_its_ids():
    with VehicleLink(sysid=7, compid=1) as (vehicle, link):
        hb = link.wait_heartbeat(3.0)
        assert hb.type == ml.MAV_TYPE_QUADROTOR
        assert link.vehicle == (7, 1)


def test_udpout_reaches_a_listening_vehicle():
    with VehicleLink(gcs_listens=False) as (vehicle, link):
        assert link.wait_heartbeat(3.0).type == ml.MAV_TYPE_QUADROTOR


def test_wait_heartbeat_times_out_with_a_one_line_error():
    with open_link(f"udp:127.0.0.1:{free_udp_port()}") as link:
        with pytest.raises(LinkTimeout, match="no heartbeat from a vehicle"):
            link.wait_heartbeat(0.2)


def test_packet_loss_counts_exactly_the_packets_the_vehicle_never_sent():
    with VehicleLink(lose_every=4, telemetry_hz=50) as (vehicle, link):
        link.wait_heartbeat(3.0)
        assert vehicle.wait_for(lambda: vehicle.lost_count >= 20)
        vehicle.stop()
        assert eventually(lambda: link.quality().received == vehicle.sent_count)
        q = link.quality()
        assert q.received == vehicle.sent_count
        assert q.lost == vehicle.lost_count
        assert q.loss_pct == pytest.approx(100 * vehicle.lost_count / (vehicle.sent_count + vehicle.lost_count))


def test_rates_count_each_message_type():
    with VehicleLink(telemetry_hz=20, heartbeat_hz=10) as (vehicle, link):
        link.wait_heartbeat(3.0)
        vehicle.wait_for(lambda: False, timeout=2.2)   # a full window of traffic
        rates = link.quality().rates_hz
        # Both sides pace by the same wall clock; the window edges allow a count of +-1 each.
        assert rates["ATTITUDE"] == pytest.approx(20, abs=1.5)
        assert rates["HEARTBEAT"] == pytest.approx(10, abs=1.5)


def test_tlog_is_readable_by_pymavlink_with_timestamps(tmp_path):
    path = tmp_path / "session.tlog"
    with VehicleLink(link_kw={"tlog": path}) as (vehicle, link):
        link.wait_heartbeat(3.0)
        commands.arm(link)
        link.stop_tlog()
    raw = path.read_bytes()
    (usec,) = struct.unpack(">Q", raw[:8])
    assert raw[8] == 0xFD                        # a MAVLink 2 frame follows the 8-byte time
    log = mavutil.mavlink_connection(str(path))
    kinds, times = [], []
    while (m := log.recv_msg()) is not None:
        kinds.append(m.get_type())
        times.append(m._timestamp)
    assert "HEARTBEAT" in kinds and "COMMAND_LONG" in kinds and "COMMAND_ACK" in kinds
    assert times[0] == pytest.approx(usec * 1e-6)
    assert times == sorted(times)


def test_key_file_is_64_hex_characters(tmp_path):
    good = tmp_path / "key"
    good.write_text("00112233445566778899aabbccddeeff" * 2 + "\n")
    assert read_key_file(good) == bytes.fromhex("00112233445566778899aabbccddeeff" * 2)
    bad = tmp_path / "short"
    bad.write_text("0011")
    with pytest.raises(LinkError, match="64 hex characters"):
        read_key_file(bad)
    with pytest.raises(LinkError, match="cannot read the signing key"):
        read_key_file(tmp_path / "missing")


def test_a_signing_vehicle_ignores_unsigned_commands_and_obeys_signed_ones():
    key = bytes(range(32))
    with VehicleLink(signing_key=key) as (vehicle, link):
        link.wait_heartbeat(3.0)
        with pytest.raises(LinkTimeout):
            commands.arm(link, timeout=0.2, tries=2)
        assert not vehicle.armed
    with VehicleLink(signing_key=key, link_kw={"signing_key": key}) as (vehicle, link):
        link.wait_heartbeat(3.0)
        assert commands.arm(link).result_name == "MAV_RESULT_ACCEPTED"
        assert vehicle.armed
        assert vehicle.commands[-1].get_signed()


def test_a_listening_ground_answers_the_first_vehicle_heartbeat_at_once():
    # The periodic heartbeat is 10 s away, and the one sent on opening had nowhere to go: the
    # heartbeat the vehicle gets is the answer to its own first one.
    with VehicleLink(link_kw={"heartbeat_hz": 0.1}) as (vehicle, link):
        link.wait_heartbeat(3.0)
        assert vehicle.wait_for(lambda: len(vehicle.gcs_heartbeats) >= 1, timeout=1.0)
        assert vehicle.gcs_heartbeats[0].type == ml.MAV_TYPE_GCS
