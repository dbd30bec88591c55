"""The exit and signal guard: every open Robot is stopped on the way out of the process.

* :data:`LIVE` holds every open robot (weakly); at interpreter exit (``atexit``, and
  ``threading``'s shutdown hook, which runs *before* non-daemon threads are joined) each is
  closed, so a control loop on a non-daemon thread cannot keep the robot driving.
* :class:`SigtermGuard` (one instance, :data:`SIGTERM_GUARD`): the library's handler for
  SIGTERM, SIGHUP and SIGQUIT, reference counted by the open robots, raising
  ``SystemExit(128 + signum)``; a second one sends the closing packets to every robot and dies
  with the usual status.
* :class:`DeferSignals`: SIGINT / SIGTERM / SIGHUP / SIGQUIT arriving while the closing packets
  go out run their handler once the packets are out.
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
    """Main thread only: SIGINT, SIGTERM, SIGHUP or SIGQUIT arriving while held run their
    handler at release.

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
        for sig in DEFERRED_SIGNALS:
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

GUARDED_SIGNALS: tuple[int, ...] = tuple(
    getattr(signal, name) for name in ("SIGTERM", "SIGHUP", "SIGQUIT") if hasattr(signal, name)
)
"""Signals whose default action kills the process without unwinding: SIGTERM (``kill``,
systemd), SIGHUP (the terminal or the SSH session closed), SIGQUIT (Ctrl-\\). Each would leave
the robot driving until the firmware watchdog (MobileSim's only warns)."""

DEFERRED_SIGNALS: tuple[int, ...] = (signal.SIGINT, *GUARDED_SIGNALS)
"""Signals held while the closing packets go out (:class:`DeferSignals`)."""


def exit_code(signum: int) -> int:
    """The exit status a shell reports for a death by ``signum`` (128 + number)."""
    return 128 + int(signum)


class SigtermGuard:
    """The library's handler for SIGTERM, SIGHUP and SIGQUIT (:data:`GUARDED_SIGNALS`),
    shared by every open Robot (reference counted).

    Installed only from the main thread and, per signal, only over SIG_DFL (an application's or
    the CLI's own handler, or SIG_IGN as ``nohup`` sets for SIGHUP, always wins); restored to
    what was there when the last holder releases it. The first such signal raises
    ``SystemExit(128 + signum)`` (143, 129, 131; the closing packets themselves are never cut
    short: :meth:`Robot.close` holds signals while it sends them). A second one is the "really
    stop" request: the closing packets are sent once more to every open robot (best effort,
    bounded wait), that signal is reset to SIG_DFL and re-raised, so the process dies with the
    usual status even if a non-daemon thread is still running.
    """

    def __init__(self) -> None:
        self._lock = threading.RLock()  # re-entrant: a signal handler may close a Robot
        self.holders = 0
        self.installed = False
        self.fired = False
        self._previous: dict[int, Any] = {}

    def handler(self, signum: int, frame: Any) -> None:
        name = _name(signum)
        if self.fired:
            log.warning("second %s: sending stop/close and exiting now", name)
            stop_all_now()
            try:
                signal.signal(signum, signal.SIG_DFL)
            except (ValueError, OSError):  # pragma: no cover
                pass
            os.kill(os.getpid(), signum)
            return
        self.fired = True
        log.warning("%s: stopping and closing the robot before exit", name)
        raise SystemExit(exit_code(signum))

    def acquire(self) -> bool:
        """Hold the handler (install it where possible); True if this call holds it."""
        if threading.current_thread() is not threading.main_thread():
            return False
        with self._lock:
            if not self.installed:
                self._previous = {}
                for sig in GUARDED_SIGNALS:
                    try:
                        if signal.getsignal(sig) is not signal.SIG_DFL:
                            continue
                        self._previous[sig] = signal.signal(sig, self.handler)
                    except (ValueError, OSError):  # pragma: no cover - no signals here
                        continue
                if not self._previous:
                    return False
                self.installed = True
                self.fired = False
            self.holders += 1
            return True

    def release(self) -> None:
        """Drop one hold; the last one restores the previous handlers (main thread only; from
        another thread the handlers stay until a later release in the main thread)."""
        with self._lock:
            self.holders = max(0, self.holders - 1)
            if self.holders or not self.installed:
                return
            if threading.current_thread() is not threading.main_thread():
                return
            for sig, prev in self._previous.items():
                try:
                    if signal.getsignal(sig) == self.handler:
                        signal.signal(sig, prev)
                except (ValueError, OSError, TypeError):  # pragma: no cover
                    pass
            self._previous = {}
            self.installed = False


def _name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:  # pragma: no cover
        return f"signal {signum}"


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
