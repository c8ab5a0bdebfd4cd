"""`quetzal xbee setup` against the emulated radio on a pseudo-terminal.

The emulator (quetzal.xbee.emulator) follows the Digi manuals' AT command mode; its own
behaviour is checked first, so the set-up tests rest on a radio that keeps the guard times.
Guard times here are 0.1 s (the radio's ATGT 64 hex), not the factory 1 s, to keep tests short.
"""

import time

import pytest
import serial

from quetzal.cli import main
from quetzal.xbee import XBeeError, XBeeSettings, configure, open_port
from quetzal.xbee.emulator import EmulatedXBee

GT_MS = 100
GUARD_S = 0.15


def radio(**kw):
    return EmulatedXBee(guard_time_ms=GT_MS, **kw)


def read_answer(port, timeout=1.0):
    deadline, buf = time.monotonic() + timeout, b""
    while time.monotonic() < deadline and not buf.endswith(b"\r"):
        buf += port.read(1)
    return buf


def test_emulator_answers_plus_plus_plus_only_after_guarded_silence():
    with radio() as r:
        with serial.Serial(r.port, 9600, timeout=0.05) as port:
            time.sleep(GUARD_S)
            port.write(b"x+++")                 # data right before the +++: no command mode
            assert read_answer(port, 2 * GUARD_S) == b""
            assert not r.command_mode and bytes(r.received_data) == b"x+++"
            time.sleep(GUARD_S)
            port.write(b"+++")
            assert read_answer(port) == b"OK\r"
            port.write(b"ATID\r")
            assert read_answer(port) == b"3332\r"     # the factory PAN id, in hex
            port.write(b"ATQQ\r")
            assert read_answer(port) == b"ERROR\r"
            port.write(b"ATMY 10000\r")               # above FFFF
            assert read_answer(port) == b"ERROR\r"


def test_setup_writes_reads_back_saves_and_leaves_command_mode():
    with radio() as r:
        port = open_port(r.port, 9600)
        try:
            read = configure(port, XBeeSettings(pan=0x1234, addr=1, dest=2, baud=57600), guard_s=GUARD_S)
        finally:
            port.close()
        assert read == {"ID": 0x1234, "MY": 1, "DH": 0, "DL": 2, "BD": 6}
        assert {k: r.saved[k] for k in read} == read       # ATWR kept them
        assert not r.command_mode and r.active_baud_code == 6
        assert r.log[-2:] == ["ATWR", "ATCN"]


def test_cli_setup_prints_the_values_read_back(capsys):
    with radio() as r:
        code = main(["xbee", "setup", r.port, "--pan", "0x3332", "--addr", "A", "--dest", "B", "--baud", "57600",
                     "--guard-time", str(GUARD_S)])
        assert code == 0
        out = capsys.readouterr().out
        assert "PAN 3332, address A, destination 0:B, 57600 baud (ATBD 6)" in out
        assert r.registers["MY"] == 0xA and r.registers["DL"] == 0xB


def test_a_radio_at_another_baud_gives_a_one_line_error(capsys):
    with radio(baud=57600) as r:
        code = main(["xbee", "setup", r.port, "--pan", "1", "--addr", "1", "--dest", "2", "--baud", "57600",
                     "--guard-time", str(GUARD_S), "--timeout", "0.2"])
        err = capsys.readouterr().err.strip()
        assert code == 1 and len(err.splitlines()) == 1
        assert err.startswith(f"quetzal xbee: error: no OK after +++ on {r.port} at 9600 baud")


def test_a_refused_setting_is_named():
    with radio(max_baud_code=7) as r:   # a radio without 230400
        port = open_port(r.port, 9600)
        try:
            with pytest.raises(XBeeError, match="the radio refused ATBD8"):
                configure(port, XBeeSettings(1, 1, 2, 230400), guard_s=GUARD_S, timeout=0.3)
        finally:
            port.close()


@pytest.mark.parametrize("args, words", [
    (["--pan", "xyz"], "not a hex number"),
    (["--pan", "10000"], "must be in [0, FFFF]"),
    (["--baud", "12345"], "invalid choice"),
])
def test_bad_arguments_exit_2(args, words, capsys):
    base = {"--pan": "1", "--addr": "1", "--dest": "2", "--baud": "57600"}
    base.update(dict(zip(args[::2], args[1::2])))
    argv = ["xbee", "setup", "/dev/null"] + [x for kv in base.items() for x in kv]
    assert main(argv) == 2
    assert words in capsys.readouterr().err


def test_a_missing_port_is_bad_input_exit_2(capsys, tmp_path):
    # A PORT that cannot be opened is the user's input, as gcs's serial:DEVICE is; exit 1 is kept
    # for a radio that does not answer.
    assert main(["xbee", "setup", str(tmp_path / "ttyNONE"), "--pan", "1", "--addr", "1", "--dest", "2",
                 "--baud", "9600"]) == 2
    err = capsys.readouterr().err
    assert "cannot open" in err and len(err.splitlines()) == 1
