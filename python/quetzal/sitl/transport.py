"""The SITL's ground links: UDP (as PX4 SITL: send to a ground station's port, reply to whoever
writes) and a pseudo-terminal that behaves like an XBee serial link (baud-rate pacing, the
radio's payload size, latency and optional packet loss)."""

from __future__ import annotations

import os
import random
import socket
import termios
import time
import tty
from collections import deque

from quetzal.sitl.frames import split_frames

__all__ = ["UdpTransport", "PtyTransport", "parse_host_port", "TransportError"]

UDP_MAX = 1400          # bytes per datagram: under a typical MTU, like PX4's buffer
PEER_TIMEOUT_S = 5.0    # a ground station that wrote to us is answered for this long after


class TransportError(RuntimeError):
    """A link that cannot be opened; the message is one line."""


def parse_host_port(text: str, what: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not host:
        raise TransportError(f"{what} must be HOST:PORT, got {text!r}")
    try:
        number = int(port)
    except ValueError:
        raise TransportError(f"{what}: port {port!r} is not a number") from None
    if not 0 <= number <= 65535:
        raise TransportError(f"{what}: port {number} is not in 0..65535")
    return host, number


class UdpTransport:
    def __init__(self, gcs: tuple[str, int], bind: tuple[str, int] = ("127.0.0.1", 0)):
        self.gcs = gcs
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind(bind)
        except OSError as e:
            self.sock.close()
            raise TransportError(f"cannot bind UDP {bind[0]}:{bind[1]}: {e.strerror}") from None
        self.sock.setblocking(False)
        self.peers: dict[tuple[str, int], float] = {}

    @property
    def local(self) -> tuple[str, int]:
        return self.sock.getsockname()

    def fileno(self) -> int:
        return self.sock.fileno()

    def receive(self) -> list[bytes]:
        """The datagrams waiting, each whole: the firmware parses them one by one (a frame never
        spans two), so garbage from one sender cannot swallow another's frames."""
        data = []
        while True:
            try:
                chunk, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionRefusedError:  # an earlier send found no listener: not an error
                continue
            self.peers[addr] = time.monotonic()
            data.append(chunk)
        return data

    def send(self, data: bytes) -> None:
        if not data:
            return
        now = time.monotonic()
        targets = {self.gcs, *(a for a, t in self.peers.items() if now - t < PEER_TIMEOUT_S)}
        for chunk in split_frames(data, UDP_MAX):
            for addr in targets:
                try:
                    self.sock.sendto(chunk, addr)
                except (BlockingIOError, ConnectionRefusedError, InterruptedError):
                    pass  # nobody listening yet, or the socket is full: telemetry is best effort
                except OSError as e:
                    raise TransportError(f"UDP send to {addr[0]}:{addr[1]}: {e.strerror}") from None

    def close(self) -> None:
        self.sock.close()


class _RadioDirection:
    """One direction of the radio: bytes queue at the serial rate, leave in packets of at most
    `payload` bytes after `latency_s`, and each packet is lost with probability `loss`. A sender
    faster than the line fills the buffer (a UART's ring, the radio's own buffer); packets that
    do not fit are dropped whole and counted, as a board's serial driver would, so a saturated
    link loses messages instead of delaying everything without bound."""

    def __init__(self, baud: int, payload: int, latency_s: float, loss: float, rng: random.Random,
                 buffer_bytes: int = 1024):
        self.byte_s = 10.0 / baud  # 8N1: ten bits per byte
        self.payload, self.latency_s, self.loss, self.rng = payload, latency_s, loss, rng
        self.buffer_s = buffer_bytes * self.byte_s
        self.queue = bytearray()
        self.in_flight: deque[tuple[float, bytes]] = deque()
        self.line_free_at = 0.0
        self.sent = self.lost = self.overflowed = 0

    def push(self, data: bytes, now: float) -> None:
        self.queue += data
        for chunk in split_frames(bytes(self.queue), self.payload):
            start = max(now, self.line_free_at)
            if start - now + len(chunk) * self.byte_s > self.buffer_s:
                self.overflowed += 1
                continue
            self.line_free_at = start + len(chunk) * self.byte_s
            if self.loss > 0.0 and self.rng.random() < self.loss:
                self.lost += 1
                continue
            self.sent += 1
            self.in_flight.append((self.line_free_at + self.latency_s, chunk))
        self.queue.clear()

    def due(self, now: float) -> bytes:
        out = []
        while self.in_flight and self.in_flight[0][0] <= now:
            out.append(self.in_flight.popleft()[1])
        return b"".join(out)


class PtyTransport:
    """A pseudo-terminal pair: the ground station opens `.name` as its serial port."""

    def __init__(self, baud: int = 57600, payload: int = 100, latency_s: float = 0.01, loss: float = 0.0,
                 seed: int = 1, link: str | None = None):
        if baud <= 0 or payload <= 0 or latency_s < 0.0 or not 0.0 <= loss < 1.0:
            raise TransportError("serial link: baud and payload must be > 0, latency >= 0, loss in [0, 1)")
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        attrs = termios.tcgetattr(self.slave)
        attrs[3] &= ~termios.ECHO
        termios.tcsetattr(self.slave, termios.TCSANOW, attrs)
        os.set_blocking(self.master, False)
        self.name = os.ttyname(self.slave)
        self.link = link
        if link:
            try:
                if os.path.islink(link):
                    os.unlink(link)
                os.symlink(self.name, link)
            except OSError as e:
                self.close()
                raise TransportError(f"cannot create the serial link {link}: {e.strerror}") from None
        rng = random.Random(seed)
        self.down = _RadioDirection(baud, payload, latency_s, loss, rng)  # vehicle -> ground
        self.up = _RadioDirection(baud, payload, latency_s, loss, rng)    # ground -> vehicle

    def fileno(self) -> int:
        return self.master

    def receive(self) -> bytes:
        now = time.monotonic()
        while True:
            try:
                chunk = os.read(self.master, 4096)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # EIO: no process has the port open
                break
            if not chunk:
                break
            self.up.push(chunk, now)
        return self.up.due(now)

    def send(self, data: bytes) -> None:
        now = time.monotonic()
        if data:
            self.down.push(data, now)
        out = self.down.due(now)
        while out:
            try:
                n = os.write(self.master, out)
            except (BlockingIOError, InterruptedError):
                break  # the terminal's buffer is full: like a radio's, the rest is lost
            out = out[n:]

    def close(self) -> None:
        if self.link and os.path.islink(self.link):
            os.unlink(self.link)
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass
