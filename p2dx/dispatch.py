"""Callback dispatch: the application's ``on_sip`` / ``on_event`` callbacks, never in the reader.

:class:`Callbacks` holds the subscriptions and runs them (an exception is logged and counted,
never propagated into the link's pump). :class:`Dispatcher` runs them on their own thread in
real time, fed by a bounded drop-oldest queue, so a slow or hung callback never delays
decoding, the keep-alive or the dead-man.
"""

from __future__ import annotations

import logging
import threading
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

from p2dx.clock import Clock
from p2dx.session import Event, LinkStats
from p2dx.state import RobotState

log = logging.getLogger("p2dx.robot")

SipCallback = Callable[[RobotState], None]
EventCallback = Callable[[Event], None]

CALLBACK_STALL_S = 1.0
"""A callback running longer than this (s) is reported once (``callback_stalled`` event)."""


class Callbacks:
    """The subscribed callbacks; failures go to ``stats.callback_errors`` and the log."""

    def __init__(self, stats: LinkStats) -> None:
        self._stats = stats
        self.sip: list[SipCallback] = []
        self.event: list[EventCallback] = []

    def add(self, cbs: list[Any], callback: Any) -> Callable[[], None]:
        """Append ``callback`` to ``cbs`` (:attr:`sip` or :attr:`event`); returns the
        unsubscribe function."""
        cbs.append(callback)
        return lambda: cbs.remove(callback) if callback in cbs else None

    def run_event(self, e: Event) -> None:
        """Call every event callback with ``e``."""
        self._run(self.event, e, "on_event callback failed (event %s)", e.kind)

    def run_sip(self, st: RobotState) -> None:
        """Call every SIP callback with ``st``."""
        self._run(self.sip, st, "on_sip callback failed")

    def _run(self, cbs: list[Any], arg: Any, msg: str, *msg_args: Any) -> None:
        for cb in list(cbs):
            try:
                cb(arg)
            except Exception:
                self._stats.callback_errors += 1
                log.exception(msg, *msg_args)


class Dispatcher:
    """Runs the ``on_sip`` / ``on_event`` callbacks on their own thread (real-time mode).

    The reader only queues: a slow or hung callback never delays decoding, the keep-alive or
    the dead-man. Items run one at a time in the order they were queued. The queue is bounded:
    past ``sip_cap`` pending SIPs the oldest pending SIP is dropped (and counted), past
    ``event_cap`` pending events the oldest pending event; memory never grows without bound.
    """

    def __init__(
        self,
        callbacks: Callbacks,
        clock: Clock,
        stats: LinkStats,
        sip_cap: int,
        event_cap: int = 256,
    ) -> None:
        self._callbacks = callbacks
        self._clock = clock
        self._stats = stats
        self._cv = threading.Condition(threading.RLock())  # a signal handler may re-enter
        self._sips: deque[tuple[int, RobotState]] = deque()
        self._evs: deque[tuple[int, Event]] = deque()
        self._seq = 0
        self._sip_cap = max(1, int(sip_cap))
        self._event_cap = max(1, int(event_cap))
        self._closing = False
        self.thread: threading.Thread | None = None
        self.busy: tuple[float, str] | None = None
        """(clock time (s) it started, what) of the callback item running; None when idle."""
        self.stall_reported: tuple[float, str] | None = None

    def start(self) -> None:
        with self._cv:
            if self.thread is not None or self._closing:
                return
            self.thread = threading.Thread(target=self._run, name="p2dx-callbacks", daemon=True)
            self.thread.start()

    def put(self, events: Sequence[Event], states: Sequence[RobotState]) -> None:
        """Queue events, then SIP states (drop-oldest beyond the caps)."""
        with self._cv:
            if self._closing and not events:
                return
            for e in events:
                if len(self._evs) >= self._event_cap:
                    self._evs.popleft()
                    self._stats.callback_events_dropped += 1
                self._seq += 1
                self._evs.append((self._seq, e))
            if not self._closing:
                for st in states:
                    if len(self._sips) >= self._sip_cap:
                        self._sips.popleft()
                        self._stats.callback_sips_dropped += 1
                    self._seq += 1
                    self._sips.append((self._seq, st))
            self._cv.notify()

    def close(self, timeout_s: float) -> bool:
        """Drop pending SIPs, deliver pending events, end the thread; wait up to ``timeout_s``.

        Returns False if a callback is still running (hung) when the wait ends; the thread then
        finishes the remaining events and exits on its own once the callback returns.
        """
        with self._cv:
            self._closing = True
            self._stats.callback_sips_dropped += len(self._sips)
            self._sips.clear()
            self._cv.notify()
            t = self.thread
        if t is None or t is threading.current_thread():
            return True
        t.join(timeout_s)
        return not t.is_alive()

    def _next(self) -> tuple[bool, Any] | None:
        with self._cv:
            while not self._sips and not self._evs:
                if self._closing:
                    return None
                self._cv.wait()
            if self._evs and (not self._sips or self._evs[0][0] < self._sips[0][0]):
                return False, self._evs.popleft()[1]
            return True, self._sips.popleft()[1]

    def _run(self) -> None:
        cbs = self._callbacks
        clock = self._clock
        while True:
            item = self._next()
            if item is None:
                return
            is_sip, obj = item
            self.busy = (clock.now(), "on_sip" if is_sip else f"on_event({obj.kind})")
            try:
                if is_sip:
                    cbs.run_sip(obj)
                else:
                    cbs.run_event(obj)
            finally:
                self.busy = None
