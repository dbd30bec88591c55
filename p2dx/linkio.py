"""A transport plus what every layer above it needs: clock, framer, byte counters, capture.

:class:`LinkIO` is shared by the handshake and the session so the framer's partial bytes and
the counters survive from one to the other. ``read`` on a :class:`~p2dx.clock.SimClock` whose
transport did not move time moves it by the timeout, so a deadline loop always ends.

Thread safety: every write (and a transport swap) holds one re-entrant write lock, so bytes of
two packets never interleave on the wire even when :meth:`Robot.close` runs in another thread
while a reconnect handshake is writing. Both locks are re-entrant so that a signal handler
that closes the Robot on a thread already inside a write does not deadlock (the capture
record it interrupted is then the one left out, never corrupted: ``capture_skipped``).
:meth:`cancel` makes every later non-``final`` read and
write raise :class:`Cancelled`: a handshake in progress stops at its next step, and only the
closing packets (``final=True``) still go out.
"""

from __future__ import annotations

import json
import logging
import threading
from collections import deque
from collections.abc import Iterable
from typing import Any

from p2dx.capture import EVENT, HOST_TO_ROBOT, ROBOT_TO_HOST  # the capture record codes
from p2dx.clock import Clock, SimClock
from p2dx.errors import P2dxError
from p2dx.protocol.framer import Framer
from p2dx.protocol.packet import Packet
from p2dx.transport_base import Transport

wire = logging.getLogger("p2dx.wire")



class Cancelled(P2dxError):
    """The link was cancelled (the Robot is closing); the operation was not performed."""


def hexdump(data: bytes | bytearray) -> str:
    """``FA FB 03 ...`` style (upper-case, space-separated)."""
    return " ".join(f"{b:02X}" for b in data)


class LinkIO:
    """Byte I/O with counters, a write lock and a cancel flag (reads are single-reader)."""

    def __init__(
        self,
        transport: Transport,
        clock: Clock,
        framer: Framer | None = None,
        capture: Any = None,
    ) -> None:
        self.transport = transport
        self.clock = clock
        self.framer = framer or Framer(stale_after_s=0.5)
        self.capture = capture
        self.bytes_in = 0
        self.bytes_out = 0
        self.last_tx: float | None = None
        self.last_rx: float | None = None
        self.heard: deque[int] = deque(maxlen=48)
        """The last bytes received (for error messages)."""
        self._wlock = threading.RLock()
        self._cap_lock = threading.RLock()
        self._cap_owner: int | None = None  # thread writing a capture record right now
        self.capture_skipped = 0
        """Capture records dropped because a signal handler on the writing thread re-entered
        (the packet itself was sent; only its record in the capture is missing)."""
        self._cap_t0 = clock.now()
        self._cap_last = 0.0  # time (s since _cap_t0) of the last capture record
        self._cancelled = threading.Event()

    # ------------------------------------------------------------------ cancel
    def cancel(self) -> None:
        """From now on only ``final`` writes go out; other reads/writes raise Cancelled."""
        self._cancelled.set()

    @property
    def cancelled(self) -> bool:
        """True after :meth:`cancel`."""
        return self._cancelled.is_set()

    def _check(self) -> None:
        if self._cancelled.is_set():
            raise Cancelled(f"{self.transport.description}: link is closing")

    # ------------------------------------------------------------------ capture
    def _capture(self, direction: int, data: bytes, now: float) -> None:
        cap = self.capture
        if cap is None:
            return
        me = threading.get_ident()
        # Re-entrant: a signal handler that closes the Robot may run on a thread that is in
        # the middle of a capture record; it must not deadlock (the stop must go out), and it
        # must not write into the half-written record either, so that record is skipped.
        with self._cap_lock:  # the reader thread and writers share one file
            if self._cap_owner == me:
                self.capture_skipped += 1
                return
            self._cap_owner = me
            try:
                # ``now`` was read before the lock: a thread preempted in between would write a
                # time older than the record before it; the file's order is the true order.
                t = max(0.0, now - self._cap_t0, self._cap_last)
                self._cap_last = t
                cap.write(direction, data, t)
            except Exception as exc:  # a full disk must not stop the robot being stopped
                wire.warning("capture write failed (%s); capture stopped", exc)
                self.capture = None
            finally:
                self._cap_owner = None

    def event(self, kind: str, **info: Any) -> None:
        """Put a marker in the capture (``baud`` change, ``reopen``, ``reconnect``)."""
        if self.capture is not None:
            body = json.dumps({"kind": kind, **info}, sort_keys=True).encode("utf-8")
            self._capture(EVENT, body, self.clock.now())

    # ------------------------------------------------------------------ write
    def write(self, data: bytes, *, final: bool = False) -> None:
        """Send ``data`` now (raises TransportError / LinkClosed; Cancelled unless ``final``)."""
        with self._wlock:
            if not final:
                self._check()
            self._write_locked(data)

    def write_all(self, packets: Iterable[bytes], *, final: bool = False) -> None:
        """Send ``packets`` back to back with nothing from another thread in between."""
        with self._wlock:
            for p in packets:
                if not final:
                    self._check()
                self._write_locked(p)

    def try_write_all(self, packets: Iterable[bytes], timeout_s: float) -> bool:
        """``write_all(packets, final=True)`` if the write lock is free within ``timeout_s``
        (re-entrant on this thread); False if another thread holds it that long."""
        if not self._wlock.acquire(timeout=timeout_s):
            return False
        try:
            for p in packets:
                self._write_locked(p)
            return True
        finally:
            self._wlock.release()

    def _write_locked(self, data: bytes) -> None:
        now = self.clock.now()
        if wire.isEnabledFor(logging.DEBUG):
            wire.debug("tx %s", hexdump(data))
        self.transport.write(data)
        self.bytes_out += len(data)
        self.last_tx = now
        if self.capture is not None:
            self._capture(HOST_TO_ROBOT, data, now)

    # ------------------------------------------------------------------ read
    def read(self, timeout_s: float, max_bytes: int = 4096) -> list[Packet]:
        """Read once (waiting up to ``timeout_s``) and return the complete packets."""
        self._check()
        t0 = self.clock.now()
        data = self.transport.read(max_bytes, timeout_s)
        now = self.clock.now()
        if not data:
            if isinstance(self.clock, SimClock) and now == t0 and timeout_s > 0:
                now = self.clock.advance(timeout_s)
            self.framer.expire(now)
            return []
        self.bytes_in += len(data)
        self.last_rx = now
        self.heard.extend(data)
        if wire.isEnabledFor(logging.DEBUG):
            wire.debug("rx %s", hexdump(data))
        if self.capture is not None:
            self._capture(ROBOT_TO_HOST, data, now)
        return self.framer.feed(data, now)

    def read_until(self, deadline: float, slice_s: float = 0.05) -> list[Packet]:
        """Read until the clock passes ``deadline``; return every packet received."""
        out: list[Packet] = []
        while True:
            left = deadline - self.clock.now()
            if left <= 0:
                return out
            out.extend(self.read(min(left, slice_s)))

    def next_packet(
        self, deadline: float, slice_s: float = 0.05
    ) -> tuple[Packet | None, list[Packet]]:
        """Read until a packet arrives or ``deadline``; return (first packet, the rest)."""
        while True:
            left = deadline - self.clock.now()
            if left <= 0:
                return None, []
            pkts = self.read(min(left, slice_s))
            if pkts:
                return pkts[0], pkts[1:]

    def heard_hex(self) -> str:
        """Hex of the last bytes heard, or '' if none."""
        return hexdump(bytes(self.heard))

    # ------------------------------------------------------------------ link changes
    def set_baud(self, baud: int) -> None:
        """Change the local line speed (bits/s) and mark it in the capture."""
        with self._wlock:
            self.transport.set_baud(baud)
        self.event("baud", baud=int(baud))

    def replace_transport(self, transport: Transport) -> None:
        """Swap in a reopened transport (keeps counters; resets the framer's partial bytes).

        Raises Cancelled (after closing ``transport``) if the link is being closed.
        """
        with self._wlock:
            if self._cancelled.is_set():
                try:
                    transport.close()
                except Exception:
                    pass
                raise Cancelled(f"{transport.description}: link is closing")
            self.transport = transport
            self.framer = Framer(stale_after_s=self.framer.stale_after_s)
            self.heard.clear()
        self.event("reopen", port=transport.description)
