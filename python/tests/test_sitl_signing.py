"""MAVLink 2 signing across restarts of `quetzal sitl`, with pymavlink (which signs by the spec).

The attack: a signed ARM captured from one SITL run armed a fresh one started with the same key
5 s later, because a new stream's timestamp is accepted if under a minute old. The firmware now
keeps the newest accepted timestamp in its store (beside the parameter file) and accepts nothing
at or before it after a restart.
"""

import json
import subprocess

import pytest

pytest.importorskip("pymavlink")
from pymavlink import mavutil  # noqa: E402
from sitl_client import MAV_CMD_COMPONENT_ARM_DISARM, QUETZAL, Sitl  # noqa: E402

ACCEPTED = mavutil.mavlink.MAV_RESULT_ACCEPTED
ARMED = mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
KEY = bytes(range(100, 132))


def _signed(tmp_path) -> Sitl:
    s = Sitl(tmp_path, key=KEY)
    s.heartbeat()  # first: pymavlink's connection switches to MAVLink 2 on it, with fresh signing state
    s.conn.setup_signing(KEY, sign_outgoing=True)
    s.settle()
    return s


def test_a_signed_arm_captured_before_a_restart_does_not_arm_after_it(tmp_path):
    s = _signed(tmp_path)
    try:
        arm = s.conn.mav.command_long_encode(s.conn.target_system, 1, MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                             1, 0, 0, 0, 0, 0, 0)
        captured = arm.pack(s.conn.mav)  # signed with the ground's timestamp
        s.conn.write(captured)
        ack = s.recv("COMMAND_ACK", condition=lambda m: m.command == MAV_CMD_COMPONENT_ARM_DISARM)
        assert ack is not None and ack.result == ACCEPTED
        s.recv("NO_SUCH_MESSAGE", timeout=1.5)  # the firmware saves the floor within a second
        assert s.command(MAV_CMD_COMPONENT_ARM_DISARM, 0).result == ACCEPTED
    finally:
        s.stop()

    s = _signed(tmp_path)  # a fresh run, same key, same store, seconds later
    try:
        s.conn.write(captured)
        armed = s.recv("HEARTBEAT", timeout=2.0, condition=lambda m: m.base_mode & ARMED)
        assert armed is None, "the replayed ARM armed the restarted vehicle"
        # The same command freshly signed arms it: the vehicle was armable all along.
        assert s.command(MAV_CMD_COMPONENT_ARM_DISARM, 1).result == ACCEPTED
    finally:
        s.stop()
    stored = json.loads((tmp_path / "params.signing.json").read_text())
    assert stored["timestamp_10us"] > 0


@pytest.mark.parametrize("key_hex", ["00" * 32, "ab" * 32])
def test_a_placeholder_key_is_refused_with_one_line(tmp_path, key_hex):
    key_file = tmp_path / "key.hex"
    key_file.write_text(key_hex)
    r = subprocess.run([*QUETZAL, "sitl", "--signing-key", str(key_file), "--quiet",
                        "--params", str(tmp_path / "p.json")], cwd=tmp_path, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "placeholder" in lines[0] and "Traceback" not in r.stdout + r.stderr
    assert not (tmp_path / "p.json").exists()


def test_the_store_file_is_the_timestamp_and_survives_garbage(tmp_path):
    from quetzal.sitl.sign_store import SignTimeFile

    f = SignTimeFile(tmp_path / "x.signing.json")
    assert f.load() == (0, 0)
    assert f.save(123456789) == 0 and f.load() == (0, 123456789)
    for bad in ("", "{", "[]", '{"kind": "quetzal_sitl_signing", "timestamp_10us": true}',
                '{"kind": "quetzal_sitl_signing", "timestamp_10us": -1}', "[" * 100000):
        f.path.write_text(bad)
        assert f.load() == (-1, 0)
    blocked = SignTimeFile(tmp_path / "file" / "x.signing.json")
    (tmp_path / "file").write_text("a file where a folder should be")
    assert blocked.save(1) == -1


def test_a_flood_of_unsigned_unknown_parameter_sets_cannot_hide_the_failsafe(tmp_path):
    """The attack: with signing on, each unsigned PARAM_SET for an unknown name was answered by a
    STATUSTEXT quoting it, with no limit; during such a flood (4,689 texts in 1.5 s) the ground
    never saw "Failsafe: no ground link". Answers are now rate-limited and go after the vehicle's
    own texts."""
    import socket
    import time

    s = _signed(tmp_path)
    flooder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        assert s.command(MAV_CMD_COMPONENT_ARM_DISARM, 1).result == ACCEPTED
        vehicle = next(iter(s.conn.clients))
        spam = mavutil.mavlink.MAVLink(None, srcSystem=77, srcComponent=1)  # unsigned, another sender
        frame = spam.param_set_encode(1, 1, b"NO_SUCH_PARAM_XY", 1.0, mavutil.mavlink.MAV_PARAM_TYPE_REAL32).pack(spam)
        # The signed ground is silent from here: a ground-station loss after FS_LINK_TIMEOUT (3 s).
        texts, end = [], time.monotonic() + 4.5
        while time.monotonic() < end:
            for _ in range(50):
                flooder.sendto(frame, vehicle)
            m = s.conn.recv_match(type="STATUSTEXT", blocking=True, timeout=0.002)
            while m is not None:
                texts.append(m.text)
                m = s.conn.recv_match(type="STATUSTEXT", blocking=False)
        assert any(t.startswith("Failsafe") for t in texts), texts[-5:]
        answers = sum("no parameter" in t for t in texts)
        assert answers <= 5 + 4.5 / 0.2 + 2, answers  # the burst, then one per 200 ms
    finally:
        flooder.close()
        s.stop()


def test_saves_leave_no_temporary_files_and_take_the_umask(tmp_path):
    import os

    from quetzal.sitl.sign_store import SignTimeFile

    f = SignTimeFile(tmp_path / "params.signing.json")
    old = os.umask(0o022)
    try:
        for t in range(1, 20):
            assert f.save(t) == 0
    finally:
        os.umask(old)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["params.signing.json"]
    assert (f.path.stat().st_mode & 0o777) == 0o644
    assert f.load() == (0, 19)
