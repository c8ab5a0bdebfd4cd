"""Link quality from what arrives: packet loss from MAVLink sequence numbers, message rates.

Every MAVLink sender numbers its packets 0..255 per (system, component); a jump of k from
one packet to the next means k - 1 were lost on the way (the MAVLink spec's packet-loss
method, as QGC and MAVProxy count it). Rates are counted over a sliding window.
Fed by the link's receive thread, read by the UI: guarded by a lock.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass, field

__all__ = ["LinkQuality", "QualityTracker"]


@dataclass(frozen=True)
class LinkQuality:
    """A snapshot. Rates in Hz over the last ``window_s``; loss over the whole session."""

    received: int                 # packets received (all senders)
    lost: int                     # packets missing from the sequence numbers
    loss_pct: float               # lost / (received + lost), %
    rx_bytes_per_s: float
    rx_hz: float                  # all messages
    rates_hz: dict = field(default_factory=dict)   # message name -> Hz
    heartbeat_age_s: float | None = None           # since the vehicle's last HEARTBEAT; None: never seen
    window_s: float = 2.0


class QualityTracker:
    """Accumulates packets; :meth:`snapshot` gives a :class:`LinkQuality`.

    ``clock`` (seconds, monotonic) is injectable so the tests control time.

    Parameters
    ----------
    window_s : float, optional
        The sliding window over which rates are counted, s (default 2).
    clock : callable, optional
        ``clock() -> float``, monotonic time in s (default :func:`time.monotonic`).
    """

    def __init__(self, window_s: float = 2.0, clock=time.monotonic):
        self._window = window_s
        self._clock = clock
        self._lock = threading.Lock()
        self._last_seq: dict[tuple[int, int], int] = {}
        self._received = 0
        self._lost = 0
        self._recent: deque[tuple[float, str, int]] = deque()   # (time, name, bytes)
        self._heartbeat_t: float | None = None

    def add(self, src: tuple[int, int], seq: int, name: str, nbytes: int, vehicle_heartbeat: bool = False) -> None:
        """One packet from ``src`` = (system, component) with sequence number ``seq``.

        Parameters
        ----------
        src : tuple of (int, int)
            The sender's (system id, component id); sequence numbers are counted per sender.
        seq : int
            The packet's MAVLink sequence number, 0..255.
        name : str
            The message name, for the per-message rates.
        nbytes : int
            The packet's length on the wire, bytes.
        vehicle_heartbeat : bool, optional
            True for the vehicle's HEARTBEAT, which restarts the heartbeat age.
        """
        now = self._clock()
        with self._lock:
            last = self._last_seq.get(src)
            if last is not None:
                gap = (seq - last - 1) % 256
                # A gap near 255 is a duplicate or reordered packet, not 255 losses.
                if gap < 128:
                    self._lost += gap
            self._last_seq[src] = seq
            self._received += 1
            self._recent.append((now, name, nbytes))
            if vehicle_heartbeat:
                self._heartbeat_t = now
            self._trim(now)

    def _trim(self, now: float) -> None:
        while self._recent and self._recent[0][0] < now - self._window:
            self._recent.popleft()

    def snapshot(self) -> LinkQuality:
        """The quality now.

        Returns
        -------
        LinkQuality
            Counts and loss (%) over the whole session, rates (Hz, bytes/s) over the last ``window_s``.
        """
        now = self._clock()
        with self._lock:
            self._trim(now)
            rates: dict[str, float] = {}
            nbytes = 0
            for _, name, size in self._recent:
                rates[name] = rates.get(name, 0.0) + 1.0 / self._window
                nbytes += size
            total = self._received + self._lost
            return LinkQuality(
                received=self._received, lost=self._lost,
                loss_pct=100.0 * self._lost / total if total else 0.0,
                rx_bytes_per_s=nbytes / self._window, rx_hz=len(self._recent) / self._window,
                rates_hz=dict(sorted(rates.items())),
                heartbeat_age_s=None if self._heartbeat_t is None else now - self._heartbeat_t,
                window_s=self._window)
