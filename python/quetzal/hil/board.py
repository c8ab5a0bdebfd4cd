"""The emulated board for HIL: the flight image under QEMU (run-flight.sh --hil), UART0 and UART1
on two loopback TCP sockets. :class:`QemuBoard` starts it, connects both, and always ends QEMU."""

from __future__ import annotations

import queue
import shutil
import socket
import subprocess
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
RUNNER = ROOT / "firmware" / "port" / "qemu-m4" / "run-flight.sh"
BOOT_TIMEOUT_S = 15.0


class BoardError(RuntimeError):
    """The board could not be started or stopped answering; the message is one line."""


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class QemuBoard:
    def __init__(self, image: Path, workdir: Path, params_file: str = "params.bin"):
        if shutil.which("qemu-system-arm") is None:
            raise BoardError("qemu-system-arm not found (apt-get install qemu-system-arm)")
        if not Path(image).is_file():
            raise BoardError(f"no flight image at {image} (make arm-build)")
        self.output: list[str] = []
        self._lines: queue.Queue[str] = queue.Queue()
        self.proc = None
        self.gcs = self.hil = None
        for _attempt in range(3):  # another process may take a free port before QEMU binds it
            ports = _free_port(), _free_port()
            if ports[0] == ports[1]:
                continue
            self.proc = subprocess.Popen(
                [str(RUNNER), "--tcp", str(ports[0]), "--hil", str(ports[1]), "--params", params_file, str(image)],
                cwd=workdir, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            threading.Thread(target=self._read, args=(self.proc,), daemon=True).start()
            if self._booted():
                break
            self._end()
        else:
            raise BoardError("QEMU did not boot the flight image: " + " | ".join(self.output[-5:]))
        try:  # QEMU listens before the guest runs, so the boot line means both sockets are up
            self.gcs = socket.create_connection(("127.0.0.1", ports[0]), timeout=5)
            self.hil = socket.create_connection(("127.0.0.1", ports[1]), timeout=5)
            for s in (self.gcs, self.hil):
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.gcs.setblocking(False)
        except OSError as e:
            self.stop()
            raise BoardError(f"cannot connect to the board's UARTs: {e}") from None

    def _read(self, proc) -> None:
        for line in proc.stdout:
            self._lines.put(line.rstrip("\n"))

    def _booted(self) -> bool:
        end = time.monotonic() + BOOT_TIMEOUT_S
        while time.monotonic() < end:
            try:
                line = self._lines.get(timeout=0.1)
            except queue.Empty:
                if self.proc.poll() is not None and self._lines.empty():
                    return False
                continue
            self.output.append(line)
            if line.startswith("qz_flight_qemu:"):
                return True
        return False

    @property
    def boot_line(self) -> str:
        return next((line for line in self.output if line.startswith("qz_flight_qemu:")), "")

    def _end(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)

    def stop(self) -> None:
        for s in (self.gcs, self.hil):
            if s is not None:
                s.close()
        self.gcs = self.hil = None
        self._end()
