"""Hardware in the loop on the emulated board: the ARM build of the flight firmware under QEMU
flies the simulated gimbal stand in lockstep (quetzal.hil), its sensors from the plant, its ESC
pulses driving it, a scripted ground station on its MAVLink UART.

The attitude asserted is the PLANT's (the truth, not the firmware's estimate), and the reference
is the host lockstep (qs_run via quetzal.sim) of the same scenario: the same core, compiled for
x86-64 instead of the Cortex-M4F, with the ground commands from the script instead of the link.
Skipped without qemu-system-arm or the image (QZ_ARM_BUILD, default build/arm), unless
QZ_REQUIRE_ARM=1 (make test), which makes that a failure.
"""

from __future__ import annotations

import binascii
import struct
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pymavlink")

from quetzal.hil import FrameReader, actuator_frame, run_hil, sensor_frame  # noqa: E402
from quetzal.sim.runner import run  # noqa: E402
from quetzal.sim.scenario import parse_scenario, read_scenario_file  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
STABILIZED = 3  # QzFlightMode, docs/modes.md
T_ARM, T_THROTTLE, T_STEP, T_END = 1.5, 2.0, 4.0, 5.5
CORRUPT_TICK = 2500


def stand_step(log_rate_hz: float = 100.0):
    """scenarios/stand-stabilized.toml's stand, ESCs and gyro fit, with the quick-start estimator
    (quetzal.sitl.params_file.QUICK_START) and a short script: STABILIZED, arm, hover-ish
    throttle, then a 10 deg roll stick step. Commands MANUAL_CONTROL carries exactly (thousandths),
    so that the host run's script and the board's link give the controller the same numbers."""
    _text, data = read_scenario_file(ROOT / "scenarios" / "stand-stabilized.toml")
    data["scenario"].update(duration_s=T_END, log_rate_hz=log_rate_hz)
    data["firmware"]["ahrs"] = {"tau_acc_s": 0.25, "rest_time_s": 0.3, "rest_filter_tau_s": 0.1}
    data["script"] = [{"t_s": 0.5, "cmd": "mode", "mode": "stabilized"}, {"t_s": T_ARM, "cmd": "arm"},
                      {"t_s": T_THROTTLE, "cmd": "throttle", "value": 0.4},
                      {"t_s": T_STEP, "cmd": "sticks", "value": [0.333, 0.0, 0.0]}]
    return parse_scenario(data)


def roll_pitch_deg(q: np.ndarray) -> np.ndarray:
    w, x, y, z = np.asarray(q).T
    return np.degrees(np.stack([np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
                                np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))], axis=1))


@pytest.fixture(scope="module")
def flown(flight_image, tmp_path_factory):
    return run_hil(stand_step(), flight_image, tmp_path_factory.mktemp("hil"), corrupt_ticks=(CORRUPT_TICK,))


def window(log, a: float, b: float) -> np.ndarray:
    return roll_pitch_deg(log.q)[(log.t >= a) & (log.t < b)]


def test_the_board_flies_the_stand_level_then_steps_10_deg_of_roll(flown):
    print(f"\nHIL lockstep: {flown.ticks_per_s:.0f} ticks per wall second "
          f"({len(flown.t)} ticks in {flown.wall_s:.1f} s)")
    assert "HIL lockstep on UART1" in flown.boot_line
    armed_at = flown.t[np.argmax(flown.armed)]
    assert flown.armed.any() and T_ARM <= armed_at < T_ARM + 0.05
    assert (flown.mode[flown.armed] == STABILIZED).all()
    level = window(flown, T_STEP - 1.0, T_STEP)
    assert np.abs(level.mean(axis=0)).max() < 2.0, level.mean(axis=0)
    step = window(flown, T_STEP + 1.0, T_END)
    assert abs(step[:, 0].mean() - 10.0) < 1.5, step[:, 0].mean()
    assert np.abs(step[:, 1]).max() < 2.5, step[:, 1]


def test_the_pulses_stay_in_the_escs_table_2_limits(flown):
    # Disarmed: the 5 % stop pulse of a 20 ms frame; armed: 5.4-7.6 % (6.0 % for motor 4) of it.
    assert (flown.pulse_us[~flown.armed] == 1000.0).all()
    armed = flown.pulse_us[flown.armed]
    low = np.array([5.4, 5.4, 5.5, 6.0]) * 200.0
    assert (armed >= low - 1e-3).all() and (armed <= 7.6 * 200.0 + 1e-3).all()


def test_a_corrupted_frame_is_dropped_counted_and_the_loop_carries_on(flown):
    # One flipped byte in tick CORRUPT_TICK's sensor frame: the board drops it (never steps on
    # it), NAKs, and the frame sent again is the one it flies; a clean run drops none.
    assert flown.dropped == 1 and flown.resent == 1 and flown.bad_replies == 0
    assert len(flown.t) == int(T_END * 1000) + 1
    assert np.all(np.diff(flown.t) > 0)


def test_the_arm_build_flies_what_the_host_lockstep_flies(flown):
    host = run(stand_step(log_rate_hz=1000.0))
    ref, hil = roll_pitch_deg(host.q), roll_pitch_deg(flown.q)
    n = min(len(ref), len(hil))
    assert np.allclose(np.asarray(host.t)[:n], flown.t[:n])
    # The same core in float on another CPU, commands over MAVLink instead of from the script:
    # within a fraction of a degree over the whole flight (on this toolchain it is bit for bit).
    diff = np.abs(ref[:n] - hil[:n]).max()
    print(f"\nHIL vs host lockstep: largest roll/pitch difference {diff:.3g} deg")
    assert diff < 0.1


def test_the_frames_are_the_documented_bytes():
    # Independent of both implementations: the layout written out by hand, and the CRC's check
    # value (CRC-16/CCITT-FALSE of "123456789" is 0x29B1).
    assert binascii.crc_hqx(b"123456789", 0xFFFF) == 0x29B1
    f = sensor_frame(7, 7000, (1, 2, 3), (4, 5, 6), 11.5, float("nan"), 99)
    payload = struct.pack("<IQ6Hff", 7, 7000, 1, 2, 3, 4, 5, 6, 11.5, float("nan")) + (99).to_bytes(4, "little")
    body = b"\x01" + payload
    assert f == b"\xa5\x5a" + body + binascii.crc_hqx(body, 0xFFFF).to_bytes(2, "little") and len(f) == 41
    reader = FrameReader()
    a = actuator_frame(7, (1000.0, 1100.0, 1200.0, 1300.0), True, 3, 0)
    bad = bytearray(a)
    bad[10] ^= 1
    got = reader.feed(b"\x00\xa5" + bytes(bad) + a[:5]) + reader.feed(a[5:])
    assert reader.bad == 1 and got == [(2, (7, 1000.0, 1100.0, 1200.0, 1300.0, 1, 3, 0))]
