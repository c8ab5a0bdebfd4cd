"""The emulated board for HIL: the flight image under QEMU (run-flight.sh --hil), UART0 and UART1
on two loopback TCP sockets. :class:`QemuBoard` starts it, connects both, and always ends QEMU."""

from __future__ import annotations

import os
import queue
import shutil
import socket
import subprocess
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
RUNNER = ROOT / "firmware" / "port" / "qemu-m4" / "run-flight.sh"
IMAGE_NAME = "qz_flight_qemu.elf"
BOOT_TIMEOUT_S = 15.0
BOOT_PREFIX = "qz_flight_qemu:"  # the image's first line on stdout


class BoardError(RuntimeError):
    """The board could not be started or stopped answering; the message is one line."""


def default_image() -> Path:
    """$QZ_ARM_BUILD/qz_flight_qemu.elf, QZ_ARM_BUILD defaulting to the repository's build/arm
    (an absolute QZ_ARM_BUILD replaces the repository), as `make arm-build` leaves it."""
    return ROOT / os.environ.get("QZ_ARM_BUILD", "build/arm") / IMAGE_NAME


def missing(image) -> str | None:
    """Why `image` cannot be booted here, in one line, or None."""
    if shutil.which("qemu-system-arm") is None:
        return "qemu-system-arm is not installed (make deps installs it; run make arm-build)"
    if not Path(image).is_file():
        return f"no flight image at {image} (run make arm-build)"
    return None


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class QemuProcess:
    """The image under QEMU through run-flight.sh, UART0 (and with hil=True UART1) on free loopback
    TCP ports: started once its boot line is out (QEMU listens before the guest runs, so the
    sockets are up then), its output kept in `output`, and end() always ends QEMU."""

    def __init__(self, image: Path, workdir: Path, params_file: str = "params.bin", hil: bool = False):
        reason = missing(image)
        if reason is not None:
            raise BoardError(reason)
        self.output: list[str] = []
        self._lines: queue.Queue[str] = queue.Queue()
        self.proc = None
        for _attempt in range(3):  # another process may take a free port before QEMU binds it
            self.ports = (_free_port(), _free_port()) if hil else (_free_port(),)
            if len(set(self.ports)) < len(self.ports):
                continue
            args = [str(RUNNER), "--tcp", str(self.ports[0])]
            if hil:
                args += ["--hil", str(self.ports[1])]
            self.proc = subprocess.Popen(args + ["--params", params_file, str(Path(image).resolve())], cwd=workdir,
                                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            threading.Thread(target=self._read, args=(self.proc,), daemon=True).start()
            if self._booted():
                return
            self.end()
        raise BoardError("QEMU did not boot the flight image: " + " | ".join(self.output[-5:]))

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
            if line.startswith(BOOT_PREFIX):
                return True
        return False

    def log(self) -> str:
        """Everything QEMU and the image printed so far."""
        while not self._lines.empty():
            self.output.append(self._lines.get())
        return "\n".join(self.output)

    @property
    def boot_line(self) -> str:
        return next((line for line in self.output if line.startswith(BOOT_PREFIX)), "")

    def end(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)


class QemuBoard:
    """The board for HIL: a :class:`QemuProcess` with raw sockets on its UART0 (the ground station's
    MAVLink, non-blocking) and UART1 (the lockstep frames)."""

    def __init__(self, image: Path, workdir: Path, params_file: str = "params.bin"):
        self.gcs = self.hil = None
        self.qemu = QemuProcess(image, workdir, params_file, hil=True)
        try:
            self.gcs = socket.create_connection(("127.0.0.1", self.qemu.ports[0]), timeout=5)
            self.hil = socket.create_connection(("127.0.0.1", self.qemu.ports[1]), timeout=5)
            for s in (self.gcs, self.hil):
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.gcs.setblocking(False)
        except OSError as e:
            self.stop()
            raise BoardError(f"cannot connect to the board's UARTs: {e}") from None

    @property
    def boot_line(self) -> str:
        return self.qemu.boot_line

    def stop(self) -> None:
        for s in (self.gcs, self.hil):
            if s is not None:
                s.close()
        self.gcs = self.hil = None
        self.qemu.end()
