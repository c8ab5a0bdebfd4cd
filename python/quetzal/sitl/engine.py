"""One SITL vehicle: a scenario's plant and sensors with the firmware application in the loop.

:class:`Engine` owns the C ``QsSitl`` (sim/include/qzsim/qs_sitl.h) and its parameter store, and
advances it to a given simulated time, passing the ground station's bytes in and returning the
firmware's. Pacing to the wall clock and the transports are the process's job (process.py).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from quetzal.core import ffi, lib
from quetzal.sim import structs
from quetzal.sim.scenario import Scenario, load_scenario
from quetzal.sim.schema import ScenarioError
from quetzal.sitl.params_file import ParamFile, ParamFileError
from quetzal.sitl.sign_store import SignTimeFile, sign_time_path

__all__ = ["Engine", "SitlError", "scenario_overlay"]

TX_CAPACITY = 64 * 1024
_INDEX_RE = re.compile(r"\[(\d+)\]")


class SitlError(RuntimeError):
    """A SITL that cannot start; the message is one line."""


class Engine:
    def __init__(self, scenario: Scenario | str | Path, params_path: str | Path | None = None,
                 system_id: int = 1, signing_key: bytes | None = None):
        try:
            self.scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
            self._built = structs.build(self.scenario)
        except ScenarioError as e:
            raise SitlError(str(e)) from None
        if not 1 <= system_id <= 255:
            raise SitlError(f"system id must be 1..255, got {system_id}")
        try:  # strict: a mistyped or unreadable file (ARM_CHECKS is in it) is no file to fly with
            self.params = ParamFile(params_path, scenario_overlay(self._built.scenario.firmware), strict=True)
        except ParamFileError as e:
            raise SitlError(str(e)) from None
        # cffi callbacks: kept on self so they live as long as the C struct that points at them.
        self._load_cb = ffi.callback("int(void *, float *, size_t)", self._load, error=-1)
        self._save_cb = ffi.callback("int(void *, const float *, size_t)", self._save, error=-1)
        self._store = ffi.new("QzParamStore *")
        self._store.load = self._load_cb
        self._store.save = self._save_cb
        self.sign_times = SignTimeFile(sign_time_path(Path(params_path)) if params_path is not None else None)
        self._load_sign_cb = ffi.callback("int(void *, uint64_t *)", self._load_sign, error=-1)
        self._save_sign_cb = ffi.callback("int(void *, uint64_t)", self._save_sign, error=-1)
        self._store.load_sign_time = self._load_sign_cb
        self._store.save_sign_time = self._save_sign_cb
        self.sitl = ffi.new("QsSitl *")
        err = ffi.new("char[]", structs.ERR_LEN)
        if lib.qs_sitl_init(self.sitl, self._built.scenario, self._store, system_id, err, structs.ERR_LEN) != 0:
            raise SitlError(structs.c_error(err))
        if signing_key is not None:
            if len(signing_key) != 32:
                raise SitlError("the signing key must be 32 bytes")
            self._key = ffi.new("uint8_t[32]", signing_key)
            node = ffi.addressof(self.sitl.node)
            if lib.qz_node_set_signing_key(node, self._key, _signing_epoch_10us()) != lib.QZ_OK:
                raise SitlError("the signing key is a placeholder (all 32 bytes the same), not a secret")
        self._tx = ffi.new("uint8_t[]", TX_CAPACITY)
        self._tx_len = ffi.new("size_t *")
        # What the ground sent that no tick has taken yet (none was due): stream bytes, datagrams.
        self._pending_stream = b""
        self._pending_datagrams: list[bytes] = []

    def _load(self, _ctx, values, n):
        return self.params.load_into(values, n)

    def _save(self, _ctx, values, n):
        return self.params.save_from(values, n)

    def _load_sign(self, _ctx, out):
        status, value = self.sign_times.load()
        out[0] = value
        return status

    def _save_sign(self, _ctx, value):
        return self.sign_times.save(int(value))

    @property
    def time_s(self) -> float:
        return float(self.sitl.t_s)

    @property
    def dt_s(self) -> float:
        return float(self.sitl.dt_s)

    def advance(self, until_s: float, rx: bytes | list[bytes] = b"") -> bytes:
        """Runs every tick due by until_s; rx goes to the first one. Returns the bytes sent.

        rx is what the transport delivered: ``bytes`` from a byte stream (a serial line), or a
        list of datagrams (UDP), which the firmware parses one by one, so a frame never spans two
        and one sender's garbage cannot swallow another's frames (docs/link.md, "Framing").
        """
        if isinstance(rx, (bytes, bytearray)):
            self._pending_stream += rx
        else:
            self._pending_datagrams.extend(bytes(d) for d in rx if d)
        out = []
        while True:
            c_rx, keep = self._c_rx()
            ran = lib.qs_sitl_advance(self.sitl, until_s, c_rx, self._tx, TX_CAPACITY, self._tx_len)
            del keep
            out.append(bytes(ffi.buffer(self._tx, self._tx_len[0])))
            if ran > 0:
                self._pending_stream = b""
                self._pending_datagrams = []
            if ran == 0 or self.sitl.t_s > until_s + 5e-7:
                break
        return b"".join(out)

    def _c_rx(self):
        """The pending bytes as a QsSitlRx, with the buffers it points at (alive while used)."""
        c_rx = ffi.new("QsSitlRx *")
        keep = [c_rx]
        if self._pending_stream:
            stream = ffi.from_buffer(self._pending_stream)
            keep.append(stream)
            c_rx.stream, c_rx.stream_len = stream, len(self._pending_stream)
        if self._pending_datagrams:
            dgrams = ffi.new("QzDatagram[]", len(self._pending_datagrams))
            keep.append(dgrams)
            for i, d in enumerate(self._pending_datagrams):
                buf = ffi.from_buffer(d)
                keep.append(buf)
                dgrams[i].data, dgrams[i].len = buf, len(d)
            c_rx.datagrams, c_rx.n_datagrams = dgrams, len(self._pending_datagrams)
        return c_rx, keep

    def state(self) -> dict:
        """The vehicle as it stands (for the console and the tests: the truth, not telemetry)."""
        s, last = self.sitl.plant.s, self.sitl.last
        return {"t_s": self.time_s, "armed": bool(last.vehicle.armed), "link_ok": bool(last.link_ok),
                "q": tuple(s.q), "pos_ned_m": tuple(s.pos_ned_m), "motor_w_rad_s": tuple(s.motor_w_rad_s),
                "esc_pulse_us": tuple(float(x) for x in last.vehicle.esc.pulse_us),
                "esc_duty_pct": tuple(float(x) for x in last.vehicle.esc.duty_pct), "vbat_v": float(s.vbat_v)}

    def link_stats(self):
        return lib.qz_node_link_stats(ffi.addressof(self.sitl.node))


def _signing_epoch_10us() -> int:
    """MAVLink signing timestamps count 10 us units from 2015-01-01 00:00 UTC."""
    import time

    return max(0, int((time.time() - 1420070400.0) * 1e5))


def scenario_overlay(firmware) -> dict[str, float]:
    """The scenario's firmware settings as parameter values, where they differ from the defaults.

    Each table entry's ``path`` names a field of QzVehicleSettings (e.g. ``gyro.cal_matrix[0][1]``);
    paths outside it (link settings) have no scenario value.
    """
    overlay = {}
    for e in ParamFile(None).table:
        value = _resolve(firmware, e.path)
        if value is None:
            continue
        value = float(value)
        if np.float32(value) != np.float32(e.default):
            overlay[e.name] = value
    return overlay


def _resolve(struct, path: str):
    obj = struct
    for part in path.split("."):
        name = _INDEX_RE.sub("", part)
        try:
            obj = getattr(obj, name)
            for index in _INDEX_RE.findall(part):
                obj = obj[int(index)]
        except (AttributeError, IndexError, TypeError):
            return None
    return obj if isinstance(obj, (int, float)) else None
