"""Closing a :class:`~p2dx.robot.Robot`: VEL 0, RVEL 0, ENABLE 0, CLOSE int 1, then the port --
idempotent, resumable, safe from another thread or a signal handler (docs/driver.md)."""

from __future__ import annotations

import logging
import threading

from p2dx.exit_guard import LIVE, SIGTERM_GUARD, DeferSignals, safe_close, send_final
from p2dx.linkio import LinkIO
from p2dx.session import Event, shutdown_packets

log = logging.getLogger("p2dx.robot")

CLOSE_CALLBACK_WAIT_S = 1.0
"""How long :meth:`Robot.close` waits for a running callback before leaving it to finish."""


class RobotClosing:
    """The closing side of :class:`~p2dx.robot.Robot` (a mixin over its pumps, link and hooks)."""

    # ------------------------------------------------------------------ closing
    def close(self) -> None:
        """Stop the robot and close: VEL 0, RVEL 0, ENABLE 0, CLOSE int 1, then the port.

        Idempotent and resumable (an interrupted close is finished by the next call or the
        exit hooks); safe from another thread, an ``atexit`` hook or a signal handler. Close
        wins over a reconnect in progress: the handshake is cancelled at its next step (a
        packet it is writing is finished first, never interleaved), then the four closing
        packets go out back to back on whatever link is current. A hung callback delays it by
        at most :data:`CLOSE_CALLBACK_WAIT_S`; pending SIPs for callbacks are dropped, pending
        events (ending with ``closed``) are delivered once the callback returns.
        """
        defer = DeferSignals()
        try:
            defer.hold()  # main thread: a SIGINT/SIGTERM now waits until the packets are out
            self._close_steps()
        finally:
            try:
                defer.release()  # ... and is delivered here (KeyboardInterrupt, SystemExit)
            finally:
                if self._close_done and self._sigterm_held:  # after the handler is back
                    self._sigterm_held = False
                    SIGTERM_GUARD.release()

    def _close_steps(self) -> None:
        # Every step is idempotent and the order is chosen so that an exception at any point
        # leaves the pumps stopped and a later close() (or atexit) able to finish the job:
        # stop and cancel first, the closing packets resume at the first one not yet sent,
        # and ``_close_done`` is set only at the very end.
        with self._lock:  # re-entrant: close() from a signal handler on this thread
            if self._close_done:
                LIVE.discard(self)
                return
            self._stop.set()
            self._kick.set()
            io = self._io
            io.cancel()
            self._closed = True
            interrupted = self._send_final(io)
            self._cond.notify_all()
        for t in (self._thread, self._safety):
            if t is not None and t.ident is not None and t is not threading.current_thread():
                t.join(timeout=2.0)  # (ident None: never started, a failed construction)
        safe_close(io.transport)
        if self._own_capture:
            safe_close(io.capture)
        with self._lock:
            emit = not self._closed_emitted
            self._closed_emitted = True
        if emit:
            self._emit([Event("closed", self._clock.now(), f"closed {self.description}")])
        d = self._dispatch
        if d is not None and not d.close(CLOSE_CALLBACK_WAIT_S):
            busy = d.busy
            log.warning(
                "close: the %s callback is still running after %.1f s; it is left to "
                "finish (the robot is stopped and the port closed)",
                busy[1] if busy else "last",
                CLOSE_CALLBACK_WAIT_S,
            )
        self._close_done = True
        LIVE.discard(self)  # last: until here atexit / a second close() finishes the job
        if interrupted is not None:
            raise interrupted

    def _send_final(self, io: LinkIO) -> BaseException | None:
        """Send the closing packets from the first one not yet sent (see
        :func:`p2dx.exit_guard.send_final`)."""
        return send_final(io, shutdown_packets(), self)

    def stop_now(self) -> None:
        """Best effort, bounded (0.5 s): the closing packets, now, from any thread, without
        closing (the exit guard's last resort on a second SIGTERM; :meth:`close` is the way)."""
        self._io.try_write_all(shutdown_packets(), timeout_s=0.5)
