"""One MAVLink link to one vehicle: a receive thread, the GCS heartbeat, waiters, tlog, signing.

Only the receive thread reads from the connection; every send goes through one lock, so the
heartbeat thread, the UI and a command in a worker thread never interleave bytes or sequence
numbers. Callers wait for replies through a :class:`Subscription` opened *before* the request
is sent, so a reply that arrives at once is never missed.
"""

from __future__ import annotations

import queue
import struct
import threading
import time
from pathlib import Path

from quetzal.link.errors import LinkError, LinkTimeout
from quetzal.link.mav import mavutil
from quetzal.link.quality import LinkQuality, QualityTracker
from quetzal.link.url import LinkUrl

__all__ = ["Link", "Subscription", "read_key_file", "GCS_SYSTEM_ID", "GCS_COMPONENT_ID"]

GCS_SYSTEM_ID = 255               # the ground station's conventional MAVLink system id
GCS_COMPONENT_ID = 190            # MAV_COMP_ID_MISSIONPLANNER, as QGC and MAVProxy use


class Subscription:
    """Messages of the given names, queued as they arrive, until the ``with`` block ends.

    Parameters
    ----------
    link : Link
        The link whose receive thread offers every message; :meth:`Link.subscribe` makes one and
        registers it, and leaving the ``with`` block unregisters it.
    names : iterable of str
        The MAVLink message names to queue (``"COMMAND_ACK"``, ``"PARAM_VALUE"``...).
    """

    def __init__(self, link: "Link", names):
        self._link = link
        self.names = frozenset(names)
        self._queue: queue.Queue = queue.Queue()

    def _offer(self, msg) -> None:
        if msg.get_type() in self.names:
            self._queue.put(msg)

    def get(self, timeout: float, predicate=None):
        """The next queued message for which ``predicate`` holds, or None after ``timeout`` s.

        Parameters
        ----------
        timeout : float
            How long to wait in all, s (messages that fail ``predicate`` are dropped meanwhile).
        predicate : callable or None, optional
            ``predicate(msg) -> bool``; None takes the first message queued.

        Returns
        -------
        pymavlink message or None
            The first matching message, or None when none came within ``timeout``.
        """
        deadline = time.monotonic() + timeout
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            try:
                msg = self._queue.get(timeout=remaining)
            except queue.Empty:
                return None
            if predicate is None or predicate(msg):
                return msg

    def drain(self) -> list:
        """Everything queued, without waiting.

        Returns
        -------
        list of pymavlink message
            The queued messages in arrival order (empty when none); the queue is left empty.
        """
        out = []
        while not self._queue.empty():
            out.append(self._queue.get_nowait())
        return out

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._link._unsubscribe(self)


def read_key_file(path: str | Path) -> bytes:
    """A MAVLink 2 signing key file.

    Parameters
    ----------
    path : str or pathlib.Path
        A file of 64 hex characters (whitespace ignored).

    Returns
    -------
    bytes
        The 32-byte key.

    Raises
    ------
    LinkError
        (one line) For a file that cannot be read or does not hold 64 hex characters.
    """
    try:
        text = Path(path).read_text(encoding="ascii").strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise LinkError(f"cannot read the signing key {str(path)!r}: {getattr(exc, 'strerror', None) or exc}") from None
    try:
        key = bytes.fromhex("".join(text.split()))
    except ValueError:
        key = b""
    if len(key) != 32:
        raise LinkError(f"{path}: a signing key is 64 hex characters (32 bytes)")
    return key


class Link:
    """A started MAVLink connection; make one with :func:`quetzal.link.open_link`.

    Parameters
    ----------
    conn : pymavlink mavfile
        The open connection (``mavutil.mavudp`` or ``mavutil.mavserial``); the link's receive
        thread is its only reader, and :meth:`close` closes it.
    url : LinkUrl
        Where ``conn`` goes, for messages and :attr:`serial_baud`.
    heartbeat_hz : float, optional
        The rate of the ground station's HEARTBEAT, Hz (default 1); 0 or less sends none.
    """

    def __init__(self, conn, url: LinkUrl, *, heartbeat_hz: float = 1.0):
        self.url = url
        self._conn = conn
        self._mu = mavutil()
        self._send_lock = threading.Lock()
        self._subs_lock = threading.Lock()
        self._subs: list[Subscription] = []
        self._listeners: list = []
        self._tlog = None
        self._tlog_lock = threading.Lock()
        self._stop = threading.Event()
        self._vehicle_seen = threading.Event()
        self.vehicle: tuple[int, int] | None = None   # (system, component) of the first vehicle heartbeat
        self.last_heartbeat = None
        self.bad_packets = 0
        self.error: str | None = None                  # why the receive thread stopped, if it did
        self._quality = QualityTracker()
        self._threads = [threading.Thread(target=self._rx_loop, name="mavlink-rx", daemon=True)]
        if heartbeat_hz > 0:
            self._threads.append(threading.Thread(target=self._heartbeat_loop, args=(1.0 / heartbeat_hz,),
                                                  name="mavlink-heartbeat", daemon=True))

    # ---- life cycle
    def start(self) -> "Link":
        """Starts the receive thread and, unless ``heartbeat_hz`` was 0, the heartbeat thread.

        Returns
        -------
        Link
            This link, so that ``Link(...).start()`` reads as one expression.
        """
        for t in self._threads:
            t.start()
        return self

    def close(self) -> None:
        """Stops the threads (waiting up to 1 s for each), the tlog and the connection."""
        self._stop.set()
        for t in self._threads:
            if t.is_alive() and t is not threading.current_thread():
                t.join(timeout=1.0)
        self.stop_tlog()
        try:
            self._conn.close()
        except OSError:
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ---- sending
    @property
    def mav(self):
        """The pymavlink MAVLink object, for its ``*_encode`` methods.

        Returns
        -------
        pymavlink MAVLink
            The connection's ``mav``: ``link.send(link.mav.heartbeat_encode(...))``.
        """
        return self._conn.mav

    @property
    def serial_baud(self) -> int | None:
        """The serial link's baud rate.

        Returns
        -------
        int or None
            The baud rate, bit/s, of a ``serial:`` link; None for a UDP one.
        """
        return self.url.baud if self.url.kind == "serial" else None

    def send(self, msg) -> None:
        """Packs and sends one message (from any thread), recording it in the tlog if one is open.

        Parameters
        ----------
        msg : pymavlink message
            A message made with one of :attr:`mav`'s ``*_encode`` methods.
        """
        with self._send_lock:
            self._conn.mav.send(msg)
            self._log(msg)

    def target(self) -> tuple[int, int]:
        """The vehicle the link talks to: the sender of the first vehicle HEARTBEAT heard.

        Returns
        -------
        tuple of (int, int)
            Its (system id, component id), for the ``target_system``/``target_component`` fields.

        Raises
        ------
        LinkError
            (one line) When no vehicle heartbeat has been heard yet.
        """
        if self.vehicle is None:
            raise LinkError("no vehicle heard yet (wait for its heartbeat first)")
        return self.vehicle

    def _send_heartbeat(self) -> None:
        ml = self._mu.mavlink
        try:
            self.send(self.mav.heartbeat_encode(ml.MAV_TYPE_GCS, ml.MAV_AUTOPILOT_INVALID, 0, 0, ml.MAV_STATE_ACTIVE))
        except OSError:
            pass  # a serial adapter pulled out: the receive thread reports it

    def _heartbeat_loop(self, period: float) -> None:
        # The first one at once: a vehicle listening on UDP learns where the ground is from it.
        while True:
            self._send_heartbeat()
            if self._stop.wait(period):
                return

    # ---- receiving
    def subscribe(self, *names: str) -> Subscription:
        """Queues the messages of the given names from now on; use it in a ``with`` block.

        Open it *before* sending the request whose reply it waits for.

        Parameters
        ----------
        *names : str
            The MAVLink message names to queue, e.g. ``"COMMAND_ACK"``.

        Returns
        -------
        Subscription
            Registered already; leaving its ``with`` block unregisters it.
        """
        sub = Subscription(self, names)
        with self._subs_lock:
            self._subs.append(sub)
        return sub

    def _unsubscribe(self, sub: Subscription) -> None:
        with self._subs_lock:
            if sub in self._subs:
                self._subs.remove(sub)

    def add_listener(self, callback) -> None:
        """``callback(msg)`` for every valid message, called on the receive thread (keep it short).

        Parameters
        ----------
        callback : callable
            ``callback(msg) -> None``, called with each message received, bad packets left out.
        """
        self._listeners.append(callback)

    def wait_heartbeat(self, timeout: float = 5.0):
        """The vehicle's first HEARTBEAT; :class:`LinkTimeout` when none comes in ``timeout`` s.

        Parameters
        ----------
        timeout : float, optional
            How long to wait, s (default 5); it returns at once when one was heard already.

        Returns
        -------
        pymavlink message
            The vehicle's latest HEARTBEAT.

        Raises
        ------
        LinkTimeout
            (one line) When no vehicle heartbeat came within ``timeout``.
        LinkError
            (one line) When the receive thread stopped (a serial adapter pulled out...).
        """
        if not self._vehicle_seen.wait(timeout):
            if self.error:
                raise LinkError(f"{self.url}: {self.error}")
            raise LinkTimeout(f"no heartbeat from a vehicle on {self.url} within {timeout:g} s")
        return self.last_heartbeat

    def quality(self) -> LinkQuality:
        """The link's quality now: loss, rates, the age of the vehicle's heartbeat.

        Returns
        -------
        LinkQuality
            A snapshot (rates in Hz over the last 2 s; loss over the whole session).
        """
        return self._quality.snapshot()

    def _rx_loop(self) -> None:
        conn = self._conn
        while not self._stop.is_set():
            try:
                if not conn.select(0.05):
                    continue
                while not self._stop.is_set():
                    msg = conn.recv_msg()
                    if msg is None:
                        break
                    self._dispatch(msg)
            except (OSError, ValueError) as exc:
                self.error = f"the link failed: {getattr(exc, 'strerror', None) or exc}"
                return

    def _dispatch(self, msg) -> None:
        name = msg.get_type()
        if name == "BAD_DATA" or msg.get_msgId() < 0:
            self.bad_packets += 1
            return
        vehicle_hb = name == "HEARTBEAT" and self._conn.probably_vehicle_heartbeat(msg)
        self._quality.add((msg.get_srcSystem(), msg.get_srcComponent()), msg.get_seq(), name,
                          len(msg.get_msgbuf()), vehicle_hb)
        self._log(msg)
        if vehicle_hb:
            src = (msg.get_srcSystem(), msg.get_srcComponent())
            if self.vehicle is None:
                self.vehicle = src
                # On udp: the heartbeats sent before anyone talked to us went nowhere. Answer at
                # once, so a vehicle that wants a ground heartbeat to arm has one before our commands.
                if len(self._threads) > 1:
                    self._send_heartbeat()
            if src == self.vehicle:
                self.last_heartbeat = msg
                self._vehicle_seen.set()
        with self._subs_lock:
            subs = list(self._subs)
        for sub in subs:
            sub._offer(msg)
        for callback in self._listeners:
            callback(msg)

    # ---- tlog (pymavlink's format: 8-byte big-endian microseconds since 1970, then the packet)
    def start_tlog(self, path: str | Path) -> Path:
        """Records every message sent and received to a tlog, closing any tlog open before.

        Parameters
        ----------
        path : str or pathlib.Path
            The file, appended to (pymavlink's format: 8-byte big-endian microseconds since 1970,
            then the packet).

        Returns
        -------
        pathlib.Path
            ``path``, also kept as ``tlog_path``.

        Raises
        ------
        LinkError
            (one line) When the file cannot be opened.
        """
        path = Path(path)
        try:
            f = open(path, "ab")
        except OSError as exc:
            raise LinkError(f"cannot record to {str(path)!r}: {exc.strerror or exc}") from None
        with self._tlog_lock:
            old, self._tlog, self.tlog_path = self._tlog, f, path
        if old:
            old.close()
        return path

    def stop_tlog(self) -> None:
        """Closes the tlog, if one is open."""
        with self._tlog_lock:
            f, self._tlog = self._tlog, None
        if f:
            f.close()

    @property
    def recording(self) -> bool:
        """Whether a tlog is being written.

        Returns
        -------
        bool
            True between :meth:`start_tlog` and :meth:`stop_tlog`.
        """
        return self._tlog is not None

    def _log(self, msg) -> None:
        with self._tlog_lock:
            if self._tlog is not None:
                self._tlog.write(struct.pack(">Q", int(time.time() * 1e6)) + bytes(msg.get_msgbuf()))

    # ---- signing
    def enable_signing(self, key: bytes, link_id: int = 0) -> None:
        """Signs everything sent with ``key`` (32 bytes); unsigned replies are still accepted,
        since a vehicle may sign only what it must.

        Parameters
        ----------
        key : bytes
            The 32-byte MAVLink 2 secret key (see :func:`read_key_file`).
        link_id : int, optional
            The MAVLink 2 signing link id, 0..255 (default 0).

        Raises
        ------
        LinkError
            (one line) When ``key`` is not 32 bytes.
        """
        if len(key) != 32:
            raise LinkError("a MAVLink 2 signing key is 32 bytes")
        with self._send_lock:
            self._conn.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=lambda mav, msg_id: True,
                                     link_id=link_id)
