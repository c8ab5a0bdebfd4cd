"""An emulated XBee on a pseudo-terminal, answering AT command mode as the Digi manuals describe.

Open :attr:`EmulatedXBee.port` (the pty's slave path) like the radio's USB serial port. The radio:

- enters command mode only for the guard-timed ``+++`` (silence >= GT before, the three CC
  characters less than GT apart, silence >= GT after), then answers ``OK\\r``;
- answers ``ATxx\\r`` with the register in upper-case hex, ``ATxxVALUE\\r`` with ``OK\\r`` or
  ``ERROR\\r`` (unknown command, bad hex, out of range), ``ATWR`` saves, ``ATCN`` leaves;
- leaves command mode by itself after CT x 100 ms without a command;
- applies a new ATBD when it leaves command mode, and hears nothing sent at another rate
  (the pty's termios speed stands in for the wire's), as a real UART would see only garbage.
"""

from __future__ import annotations

import os
import select
import termios
import threading
import time
import tty

__all__ = ["EmulatedXBee", "REGISTER_RANGES"]

REGISTER_RANGES = {"ID": 0xFFFF, "MY": 0xFFFF, "DH": 0xFFFFFFFF, "DL": 0xFFFFFFFF, "BD": 7, "GT": 0x0CE4,
                   "CT": 0x1770, "CC": 0xFF, "CH": 0x1A}
_RATES = {0: 1200, 1: 2400, 2: 4800, 3: 9600, 4: 19200, 5: 38400, 6: 57600, 7: 115200}
_TERMIOS = {getattr(termios, f"B{r}"): r for r in _RATES.values()}


class EmulatedXBee:
    """``with EmulatedXBee(baud=9600, guard_time_ms=100) as radio: ... radio.port ...``"""

    def __init__(self, *, baud: int = 9600, guard_time_ms: int = 1000, command_timeout_ms: int = 10000,
                 pan: int = 0x3332, max_baud_code: int = 7):
        code = {v: k for k, v in _RATES.items()}.get(baud)
        if code is None:
            raise ValueError(f"the emulated XBee runs at {sorted(_RATES.values())} baud, not {baud}")
        self.registers = {"ID": pan, "MY": 0, "DH": 0, "DL": 0, "BD": code, "GT": guard_time_ms,
                          "CT": max(command_timeout_ms // 100, 2), "CC": ord("+"), "CH": 0x0C}
        self.ranges = dict(REGISTER_RANGES, BD=max_baud_code)
        self.saved = dict(self.registers)     # non-volatile memory (ATWR)
        self.active_baud_code = code          # what the UART runs at (ATBD applies on leaving)
        self.command_mode = False
        self.received_data = bytearray()      # transparent-mode bytes (would go over the air)
        self.log: list[str] = []              # every command line received in command mode
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.port = os.ttyname(self._slave)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(timeout=2)
        os.close(self._master)
        os.close(self._slave)

    # ---- helpers
    def _gt_s(self) -> float:
        return self.registers["GT"] / 1000.0

    def _host_baud(self) -> int | None:
        return _TERMIOS.get(termios.tcgetattr(self._slave)[4])

    def _reply(self, text: str) -> None:
        os.write(self._master, text.encode("ascii") + b"\r")

    # ---- the radio
    def _run(self) -> None:
        last_byte = -1e9
        plus_times: list[float] = []
        line = bytearray()
        last_command = 0.0
        while not self._stop.is_set():
            ready, _, _ = select.select([self._master], [], [], 0.01)
            now = time.monotonic()
            if not ready:
                if len(plus_times) == 3 and now - plus_times[-1] >= self._gt_s():
                    plus_times = []
                    self.command_mode, last_command = True, now
                    line.clear()
                    self._reply("OK")
                if self.command_mode and now - last_command > self.registers["CT"] / 10.0:
                    self._leave()
                continue
            try:
                data = os.read(self._master, 256)
            except OSError:
                return
            if self._host_baud() != _RATES[self.active_baud_code]:
                last_byte = now   # framing errors: noise on the line, nothing understood
                continue
            for b in data:
                if self.command_mode:
                    if b == 0x0D:
                        last_command = now
                        self._command(line.decode("ascii", "replace").strip())
                        line.clear()
                    else:
                        line.append(b)
                    continue
                if b == self.registers["CC"] and (
                        (not plus_times and now - last_byte >= self._gt_s())
                        or (0 < len(plus_times) < 3 and now - plus_times[-1] < self._gt_s())):
                    plus_times.append(now)
                else:
                    self.received_data.extend(bytes([self.registers["CC"]]) * len(plus_times) + bytes([b]))
                    plus_times = []
                last_byte = now

    def _leave(self) -> None:
        self.command_mode = False
        self.active_baud_code = self.registers["BD"]

    def _command(self, text: str) -> None:
        self.log.append(text)
        if not text.upper().startswith("AT"):
            self._reply("ERROR")
            return
        cmd, arg = text[2:4].upper(), text[4:].strip()
        if cmd == "":
            self._reply("OK")
        elif cmd == "CN":
            self._reply("OK")
            self._leave()
        elif cmd == "WR":
            self.saved = dict(self.registers)
            self._reply("OK")
        elif cmd == "AC":
            self._reply("OK")
        elif cmd not in self.registers:
            self._reply("ERROR")
        elif not arg:
            self._reply(f"{self.registers[cmd]:X}")
        else:
            try:
                value = int(arg, 16)
            except ValueError:
                self._reply("ERROR")
                return
            if not 0 <= value <= self.ranges[cmd]:
                self._reply("ERROR")
                return
            self.registers[cmd] = value
            self._reply("OK")
