"""The lockstep loop of HIL: for tick k, the simulator's sensors go to the board in a sensor frame,
the board's ESC pulses come back in an actuator frame and drive the plant (sim/include/qzsim/qs_hil.h)
to tick k+1. The scenario's script plays on both sides: its disturbances in the plant, its ground
commands (mode, arm, throttle, sticks) as MAVLink on the board's UART0, due at *firmware* time, so
the link-loss failsafe (which counts firmware time) is fed however fast or slow the loop runs.

Before each sensor frame the ground bytes due by then are sent, and the frame carries how many
have been sent in all: the board waits for them, so every tick gets the same ground input on
every run, however the two sockets interleave.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from quetzal.core import ffi, lib
from quetzal.hil import frames
from quetzal.hil.board import BoardError, QemuBoard
from quetzal.sim import structs
from quetzal.sim.scenario import Scenario
from quetzal.sim.schema import ScenarioError
from quetzal.sitl.engine import scenario_overlay
from quetzal.sitl.params_file import QUICK_START, ParamFile

__all__ = ["HilError", "HilLog", "run_hil"]

MANUAL_CONTROL_HZ = 50.0
HEARTBEAT_HZ = 1.0
REPLY_TIMEOUT_S = 2.0  # wall time for one actuator frame before the sensor frame is sent again
MAX_TRIES = 4


class HilError(RuntimeError):
    """A HIL run that cannot start or cannot go on; the message is one line."""


class _Buffer:
    def __init__(self):
        self.data = bytearray()

    def write(self, b):
        self.data += b


class GroundStation:
    """The scenario's ground commands as MAVLink 2 bytes (pymavlink's encoder), by firmware time."""

    def __init__(self, commands, params: dict[str, float]):
        self.out = _Buffer()
        self.mav = mavlink2.MAVLink(self.out, srcSystem=255, srcComponent=190)
        self.events = sorted(commands, key=lambda c: c[0])
        self.params = dict(params)
        self.throttle, self.stick = 0.0, [0.0, 0.0, 0.0]
        self.next_mc = self.next_hb = 0.0

    def _manual_control(self) -> None:
        # node: roll = y, pitch = -x (x is forward), yaw = r, throttle = z in 0..1000
        x, y, r = (int(round(v * 1000)) for v in (-self.stick[1], self.stick[0], self.stick[2]))
        self.mav.manual_control_send(1, x, y, int(round(self.throttle * 1000)), r, 0)

    def due(self, t_s: float) -> bytes:
        if self.params:
            for name, value in self.params.items():
                self.mav.param_set_send(1, 1, name.encode(), float(value), mavlink2.MAV_PARAM_TYPE_REAL32)
            self.params = {}
        changed = False
        while self.events and self.events[0][0] <= t_s + 5e-7:
            _t, kind, index, value = self.events.pop(0)
            if kind == lib.QS_CMD_MODE:
                self.mav.command_long_send(1, 1, mavlink2.MAV_CMD_DO_SET_MODE, 0,
                                           mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, index, 0, 0, 0, 0, 0)
            elif kind == lib.QS_CMD_ARM:
                self.mav.command_long_send(1, 1, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                           1.0 if value[0] != 0 else 0.0, 0, 0, 0, 0, 0, 0)
            elif kind == lib.QS_CMD_THROTTLE:
                self.throttle, changed = min(max(value[0], 0.0), 1.0), True
            elif kind == lib.QS_CMD_STICKS:
                self.stick, changed = [min(max(v, -1.0), 1.0) for v in value], True
        if t_s + 5e-7 >= self.next_hb:
            self.mav.heartbeat_send(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            self.next_hb += 1.0 / HEARTBEAT_HZ
        if changed or t_s + 5e-7 >= self.next_mc:
            self._manual_control()
            while self.next_mc <= t_s + 5e-7:
                self.next_mc += 1.0 / MANUAL_CONTROL_HZ
        data = bytes(self.out.data)
        self.out.data.clear()
        return data


@dataclass
class HilLog:
    """One row per tick: firmware time, the plant's true attitude, the board's answer."""

    t: np.ndarray            # (N)   s
    q: np.ndarray            # (N,4) true body-to-NED [w, x, y, z], at the tick's sensor sample
    pulse_us: np.ndarray     # (N,4) the board's ESC pulses for the tick
    armed: np.ndarray        # (N)   bool
    mode: np.ndarray         # (N)   QzFlightMode flown
    dropped: int             # frames the board dropped (its count, in the last actuator frame)
    resent: int              # sensor frames sent again after a NAK or a timeout
    bad_replies: int         # board frames that failed their CRC here
    wall_s: float
    boot_line: str
    messages: list = field(default_factory=list)  # (t, MAVLink message) of the board's UART0

    @property
    def ticks_per_s(self) -> float:
        return len(self.t) / self.wall_s if self.wall_s > 0 else 0.0

    def roll_pitch_deg(self) -> np.ndarray:
        w, x, y, z = self.q.T
        roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
        pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
        return np.degrees(np.stack([roll, pitch], axis=1))


def _params_image(path: Path, values: dict[str, float]) -> None:
    """The board's parameter store (flash, here a host file) holding these values."""
    n = lib.qz_params_count()
    arr = ffi.new("float[]", n)
    ParamFile(None, values).load_into(arr, n)
    cap = lib.qz_params_image_size()
    buf, length = ffi.new("uint8_t[]", cap), ffi.new("size_t *")
    if lib.qz_params_image_write(arr, n, buf, cap, length) != lib.QZ_OK:
        raise HilError("qz_params_image_write refused the scenario's parameters")
    path.write_bytes(bytes(ffi.buffer(buf, length[0])))


def run_hil(scenario: Scenario, image: Path, workdir: Path, link_params: dict[str, float] | None = None,
            corrupt_ticks=(), duration_s: float | None = None) -> HilLog:
    """Flies `scenario` on the board image under QEMU in lockstep.

    The scenario's firmware settings are in the board's parameter file at boot, except
    link_params (default: the quick-start estimator set), which the ground station sets with
    PARAM_SET at t = 0. A tick in corrupt_ticks first gets its sensor frame with one byte flipped.
    """
    link_params = dict(QUICK_START if link_params is None else link_params)
    try:
        built = structs.build(scenario)
    except ScenarioError as e:
        raise HilError(str(e)) from None
    sc = built.scenario
    err = ffi.new("char[]", structs.ERR_LEN)
    hil = ffi.new("QsHil *")
    if lib.qs_hil_init(hil, sc, err, structs.ERR_LEN) != 0:
        raise HilError(structs.c_error(err))
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    board_values = {k: v for k, v in scenario_overlay(sc.firmware).items() if k not in link_params}
    board_values["IMU_RATE"] = float(sc.firmware_rate_hz)
    _params_image(workdir / "params.bin", board_values)
    commands = [(c.t_s, c.kind, c.index, tuple(c.value)) for c in (sc.commands[i] for i in range(sc.n_commands))]
    ground = GroundStation(commands, link_params)
    ticks = int(np.floor((duration_s if duration_s is not None else sc.duration_s) * sc.firmware_rate_hz + 1e-6)) + 1
    try:
        board = QemuBoard(Path(image).resolve(), workdir)
    except BoardError as e:
        raise HilError(str(e)) from None
    try:
        return _loop(board, hil, ground, ticks, set(corrupt_ticks), err)
    finally:
        board.stop()


def _loop(board: QemuBoard, hil, ground: GroundStation, ticks: int, corrupt: set, err) -> HilLog:
    t, q = np.zeros(ticks), np.zeros((ticks, 4))
    pulse, armed, mode = np.zeros((ticks, 4)), np.zeros(ticks, bool), np.zeros(ticks, np.uint8)
    reader, uplink = frames.FrameReader(), mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    uplink.robust_parsing = True
    messages, sent, resent, dropped = [], 0, 0, 0
    pulses = ffi.new("float[4]")
    pending: list = []
    board.hil.settimeout(REPLY_TIMEOUT_S)
    start = time.perf_counter()
    for k in range(ticks):
        data = ground.due(hil.t_s)
        if data:
            board.gcs.sendall(data)  # small: the board reads UART0 every tick
            sent += len(data)
        s = hil.sample
        frame = frames.sensor_frame(k, hil.time_us, s.gyro_counts, s.acc_counts, hil.plant.s.vbat_v,
                                    hil.plant.s.ibat_a, sent)
        if k in corrupt:
            bad = bytearray(frame)
            bad[8] ^= 0x40  # inside time_us: the CRC no longer matches
            board.hil.sendall(bytes(bad))
        else:
            board.hil.sendall(frame)
        reply, tries = None, 1
        while reply is None:
            while not pending:
                try:
                    chunk = board.hil.recv(4096)
                except TimeoutError:
                    chunk = None
                if not chunk:
                    if chunk is not None or tries >= MAX_TRIES:
                        raise HilError(f"tick {k}: the board stopped answering "
                                       f"(QEMU: {board.boot_line or 'no boot line'})")
                    tries, resent = tries + 1, resent + 1
                    board.hil.sendall(frame)
                    continue
                pending += reader.feed(chunk)
            kind, fields = pending.pop(0)
            if kind == frames.ACTUATOR and fields[0] == k:
                reply = fields
            elif kind == frames.NAK and fields[0] == k:  # our frame k was dropped: send it again
                resent += 1
                board.hil.sendall(frame)
        t[k], q[k] = hil.t_s, tuple(hil.plant.s.q)
        pulse[k], armed[k], mode[k], dropped = reply[1:5], bool(reply[5]), reply[6], reply[7]
        pulses[0:4] = reply[1:5]
        if lib.qs_hil_step(hil, pulses, err, structs.ERR_LEN) != 0:
            raise HilError(f"tick {k}: {structs.c_error(err)}")
        if k % 20 == 0:
            _drain(board, uplink, messages, t[k])
    wall = time.perf_counter() - start
    _drain(board, uplink, messages, t[-1])
    return HilLog(t, q, pulse, armed, mode, dropped, resent, reader.bad, wall, board.boot_line, messages)


def _drain(board: QemuBoard, uplink, messages: list, t_s: float) -> None:
    """The board's MAVLink so far (decoded by pymavlink), so its socket never backs up."""
    while True:
        try:
            chunk = board.gcs.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        if not chunk:
            return
        for m in uplink.parse_buffer(chunk) or []:
            if m.get_type() != "BAD_DATA":
                messages.append((t_s, m))
