"""The exit and signal guard: every open Robot is stopped on the way out of the process.

* :data:`LIVE` holds every open robot (weakly); at interpreter exit (``atexit``, and
  ``threading``'s shutdown hook, which runs *before* non-daemon threads are joined) each is
  closed, so a control loop on a non-daemon thread cannot keep the robot driving.
* :class:`SigtermGuard` (one instance, :data:`SIGTERM_GUARD`): the library's SIGTERM handler,
  reference counted by the open robots, raising ``SystemExit(143)``; a second SIGTERM sends the
  closing packets to every robot and dies with the usual status.
* :class:`DeferSignals`: SIGINT / SIGTERM arriving while the closing packets go out run their
  handler once the packets are out.
* :func:`send_final`: the closing packets, resumable, even if an interrupt lands mid-write.

A guarded object needs ``close()`` and ``stop_now()`` (the closing packets, best effort, never
blocking for long). Nothing here knows the protocol.
"""

from __future__ import annotations

import atexit
import logging
import os
import signal
import threading
import weakref
from typing import Any, Protocol

from p2dx.errors import TransportError
from p2dx.linkio import LinkIO

log = logging.getLogger("p2dx.robot")


class Guarded(Protocol):
    """What the exit hooks need of an open robot."""

    def close(self) -> None: ...

    def stop_now(self) -> None: ...


LIVE: weakref.WeakSet[Guarded] = weakref.WeakSet()
"""Every open (not completely closed) robot."""


def close_all_at_exit() -> None:
    """Close every open robot (what atexit does; also the end of an interrupted close)."""
    for r in list(LIVE):
        try:
            r.close()
        except Exception:  # pragma: no cover - best effort at interpreter exit
            pass


atexit.register(close_all_at_exit)
# threading._shutdown runs these hooks *before* it joins non-daemon threads (atexit runs only
# after): a control loop on a non-daemon thread must not keep the robot driving while the
# main thread has already exited (SIGTERM → SystemExit in the main thread).
if hasattr(threading, "_register_atexit"):
    try:
        threading._register_atexit(close_all_at_exit)  # type: ignore[attr-defined]
    except Exception:  # pragma: no cover - other Pythons / already shutting down
        pass


def stop_all_now() -> None:
    """Best effort, never blocking for long: the closing packets to every open robot."""
    for r in list(LIVE):
        try:
            r.stop_now()
        except Exception:  # pragma: no cover - best effort before the process dies
            pass


class DeferSignals:
    """Main thread only: SIGINT / SIGTERM arriving while held run their handler at release.

    Used around the closing packets, so a Ctrl-C or SIGTERM cannot cut them short: the
    handler (KeyboardInterrupt, the SIGTERM SystemExit, an application's handler) runs once
    the packets are out. Elsewhere it does nothing (Python runs handlers in the main thread).
    """

    def __init__(self) -> None:
        self.saved: list[tuple[int, Any]] = []
        self.pending: list[int] = []

    def _record(self, signum: int, frame: Any) -> None:
        self.pending.append(signum)

    def hold(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                h = signal.getsignal(sig)
                if callable(h):
                    self.saved.append((sig, h))  # before the swap: release always restores
                    signal.signal(sig, self._record)
            except (ValueError, OSError, TypeError):  # pragma: no cover
                pass

    def release(self) -> None:
        saved, self.saved = self.saved, []
        handlers = dict(saved)
        for sig, h in reversed(saved):
            try:
                if signal.getsignal(sig) == self._record:
                    signal.signal(sig, h)
            except (ValueError, OSError, TypeError):  # pragma: no cover
                pass
        pending, self.pending = self.pending, []
        for signum in pending:
            h = handlers.get(signum)
            if callable(h):
                h(signum, None)  # may raise (KeyboardInterrupt, SystemExit): re-delivered


SIGTERM_EXIT = 143
"""The ``SystemExit`` code raised by the SIGTERM handler (128 + 15, as shells report it)."""


class SigtermGuard:
    """The library's SIGTERM handler, shared by every open Robot (reference counted).

    Installed only from the main thread and only over SIG_DFL (an application's or the CLI's
    own handler always wins); restored to what was there when the last holder releases it.
    The first SIGTERM raises ``SystemExit(143)`` (the closing packets themselves are never
    cut short: :meth:`Robot.close` holds signals while it sends them). A second SIGTERM is
    the "really stop" request: the closing packets are sent once more to every open robot
    (best effort, bounded wait), SIGTERM is reset to SIG_DFL and re-raised, so the process
    dies with the usual SIGTERM status even if a non-daemon thread is still running.
    """

    def __init__(self) -> None:
        self._lock = threading.RLock()  # re-entrant: a signal handler may close a Robot
        self.holders = 0
        self.installed = False
        self.fired = False
        self._previous: Any = None

    def handler(self, signum: int, frame: Any) -> None:
        if self.fired:
            log.warning("second SIGTERM: sending stop/close and exiting now")
            stop_all_now()
            try:
                signal.signal(signal.SIGTERM, signal.SIG_DFL)
            except (ValueError, OSError):  # pragma: no cover
                pass
            os.kill(os.getpid(), signal.SIGTERM)
            return
        self.fired = True
        log.warning("SIGTERM: stopping and closing the robot before exit")
        raise SystemExit(SIGTERM_EXIT)

    def acquire(self) -> bool:
        """Hold the handler (install it if possible); True if this call holds it."""
        if threading.current_thread() is not threading.main_thread():
            return False
        with self._lock:
            if not self.installed:
                try:
                    if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
                        return False
                    self._previous = signal.signal(signal.SIGTERM, self.handler)
                except (ValueError, OSError):  # pragma: no cover - no signals here
                    return False
                self.installed = True
                self.fired = False
            self.holders += 1
            return True

    def release(self) -> None:
        """Drop one hold; the last one restores the previous handler (main thread only; from
        another thread the handler stays until a later release in the main thread)."""
        with self._lock:
            self.holders = max(0, self.holders - 1)
            if self.holders or not self.installed:
                return
            if threading.current_thread() is not threading.main_thread():
                return
            try:
                if signal.getsignal(signal.SIGTERM) == self.handler:
                    signal.signal(signal.SIGTERM, self._previous)
            except (ValueError, OSError, TypeError):  # pragma: no cover
                pass
            self.installed = False


SIGTERM_GUARD = SigtermGuard()
"""The one SIGTERM guard of the process."""


def send_final(
    io: LinkIO,
    packets: list[bytes],
    progress: Any = None,
    interrupted: BaseException | None = None,
) -> BaseException | None:
    """Write the closing packets even if a KeyboardInterrupt/SIGTERM lands in the middle.

    ``progress._final_next`` (when given) is the index of the next packet to send: it moves
    only after a packet is fully written, so a close() that was interrupted anyway resumes
    where it stopped. An interrupt caught here is returned (to re-raise once the port is
    closed). A link error ends the attempt quietly: the firmware watchdog is then the last line
    of defence. (Everything is inside the ``try``: an interrupt at any line is caught.)
    """
    while True:
        try:
            holder = progress if progress is not None else _Progress()
            progress = holder
            while holder._final_next < len(packets):
                io.write(packets[holder._final_next], final=True)
                holder._final_next += 1
            return interrupted
        except (TransportError, OSError) as exc:
            if progress is not None:
                progress._final_next = len(packets)
            log.info("close: could not send stop/close (%s)", exc)
            return interrupted
        except BaseException as exc:  # KeyboardInterrupt / SystemExit mid-close: go on
            if interrupted is None:
                interrupted = exc  # the packet is resent (a duplicate is harmless)


class _Progress:
    """A resume point for :func:`send_final` when the caller keeps none."""

    _final_next = 0


def safe_close(obj: Any) -> None:
    """``obj.close()`` if there is an ``obj``, ignoring its errors (cleanup on a way out)."""
    if obj is None:
        return
    try:
        obj.close()
    except Exception:
        pass
