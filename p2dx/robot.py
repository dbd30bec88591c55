"""``Robot``: a connection to a Pioneer that keeps the link alive and the robot safe.

One logic path (:class:`p2dx.session.Session`), two pumps:

* real links (real clock): a background reader thread blocks in ``transport.read`` with a
  short timeout, decodes every packet as it arrives, runs the timers and wakes waiters. It
  never runs user code: ``on_sip`` / ``on_event`` callbacks run on a callback thread fed by a
  bounded drop-oldest queue (:class:`_Dispatcher`), and a safety-timer thread enforces the
  dead-man on its own, so a hung callback (or a stuck read) never leaves the robot driving;
* a transport on a :class:`~p2dx.clock.SimClock` (firmware_mock ``SimLink``): no thread at all;
  :meth:`Robot.wait_sip` pumps the transport itself (a read with a timeout advances simulated
  time) and runs the keep-alive / dead-man checks at each pump.

Safety (docs/driver.md): PULSE after 500 ms of silence and VEL/RVEL re-sent every 500 ms, so
the firmware watchdog never trips while the host is alive; a host-side dead-man zeroes the
velocity when the application stops calling :meth:`Robot.set_velocity` for ``deadman_s``,
and stops a MOVE/HEAD/DHEAD (or any motion the SIPs show) when the application makes no call
at all for ``deadman_s``; no SIP for ``link_timeout_s`` → ``link_lost`` event,
:class:`~p2dx.errors.LinkLost` for waiters, reconnection with capped exponential backoff,
motors left disabled. These exit paths send VEL 0, RVEL 0, ENABLE 0, CLOSE int 1 and close
the port: :meth:`close`, context exit, exceptions, interpreter exit (atexit), SIGTERM (with
``handle_sigterm=True``, the default: SIGTERM then raises ``SystemExit(143)`` in the main
thread, so the paths above run), and a link loss (best effort, before the port is closed).
SIGKILL, a power cut or a crash of the interpreter itself cannot be caught: the firmware
watchdog (2 s) is then the last line of defence. :meth:`close` is safe from another thread
and wins over a reconnect in progress (the handshake is cancelled through
:class:`~p2dx.linkio.LinkIO`; packets never interleave).
"""

from __future__ import annotations

import atexit
import logging
import os
import signal
import threading
import weakref
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from p2dx.clock import Clock, MonotonicClock, SimClock
from p2dx.errors import LinkLost, P2dxError, TransportError
from p2dx.handshake import HandshakeResult, handshake
from p2dx.linkio import Cancelled, LinkIO
from p2dx.params import ModelParams, model_params
from p2dx.protocol.sip import Config, Identity
from p2dx.session import Event, LinkStats, Session, shutdown_packets
from p2dx.state import RobotState
from p2dx.transport_base import Transport

log = logging.getLogger("p2dx.robot")

_LIVE: weakref.WeakSet[Robot] = weakref.WeakSet()


def _close_all_at_exit() -> None:
    for r in list(_LIVE):
        try:
            r.close()
        except Exception:  # pragma: no cover - best effort at interpreter exit
            pass


atexit.register(_close_all_at_exit)
# threading._shutdown runs these hooks *before* it joins non-daemon threads (atexit runs only
# after): a control loop on a non-daemon thread must not keep the robot driving while the
# main thread has already exited (SIGTERM → SystemExit in the main thread).
if hasattr(threading, "_register_atexit"):
    try:
        threading._register_atexit(_close_all_at_exit)  # type: ignore[attr-defined]
    except Exception:  # pragma: no cover - other Pythons / already shutting down
        pass


def _stop_all_now() -> None:
    """Best effort, never blocking for long: the closing packets to every open robot."""
    for r in list(_LIVE):
        try:
            r._io.try_write_all(shutdown_packets(), timeout_s=0.5)
        except Exception:  # pragma: no cover - best effort before the process dies
            pass


class _DeferSignals:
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


class _SigtermGuard:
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

    def _handler(self, signum: int, frame: Any) -> None:
        if self.fired:
            log.warning("second SIGTERM: sending stop/close and exiting now")
            _stop_all_now()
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
                    self._previous = signal.signal(signal.SIGTERM, self._handler)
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
                if signal.getsignal(signal.SIGTERM) == self._handler:
                    signal.signal(signal.SIGTERM, self._previous)
            except (ValueError, OSError, TypeError):  # pragma: no cover
                pass
            self.installed = False


_SIGTERM = _SigtermGuard()

SipCallback = Callable[[RobotState], None]
EventCallback = Callable[[Event], None]

CALLBACK_STALL_S = 1.0
"""A callback running longer than this (s) is reported once (``callback_stalled`` event)."""


class _Dispatcher:
    """Runs the ``on_sip`` / ``on_event`` callbacks on their own thread (real-time mode).

    The reader only queues: a slow or hung callback never delays decoding, the keep-alive or
    the dead-man. Items run one at a time in the order they were queued. The queue is bounded:
    past ``sip_cap`` pending SIPs the oldest pending SIP is dropped (and counted), past
    ``event_cap`` pending events the oldest pending event; memory never grows without bound.
    """

    def __init__(
        self, robot: Robot, stats: LinkStats, sip_cap: int, event_cap: int = 256
    ) -> None:
        self._robot = robot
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
        r = self._robot
        clock = r._clock
        while True:
            item = self._next()
            if item is None:
                return
            is_sip, obj = item
            self.busy = (clock.now(), "on_sip" if is_sip else f"on_event({obj.kind})")
            try:
                if is_sip:
                    r._run_sip_callbacks(obj)
                else:
                    r._run_event_callbacks(obj)
            finally:
                self.busy = None


class Robot:
    """An open connection; use :meth:`Robot.connect` (or :func:`p2dx.connect`) to make one.

    Use it as a context manager; leaving the block (normally or by an exception) stops the
    robot and closes the connection.
    """

    def __init__(
        self,
        io: LinkIO,
        result: HandshakeResult,
        *,
        opener: Callable[[], Transport] | None = None,
        threaded: bool | None = None,
        deadman_s: float | None = 0.5,
        link_timeout_s: float = 2.0,
        reconnect: bool = True,
        reconnect_attempts: int | None = 10,
        backoff_s: tuple[float, float] = (0.5, 5.0),
        vel2: bool = False,
        handshake_options: dict[str, Any] | None = None,
        read_slice_s: float = 0.05,
        own_capture: bool = False,
        callback_queue: int = 16,
        sigterm_held: bool = False,
    ) -> None:
        self._sigterm_held = False  # taken over at the end (connect releases it on failure)
        self._io = io
        self._clock = io.clock
        self._opener = opener
        self._threaded = (not isinstance(io.clock, SimClock)) if threaded is None else threaded
        self._opts = dict(deadman_s=deadman_s, link_timeout_s=link_timeout_s, vel2=vel2)
        self._reconnect = reconnect and opener is not None
        self._attempts_max = reconnect_attempts
        self._backoff = backoff_s
        self._hs_opts = dict(handshake_options or {})
        self._slice = read_slice_s
        self._own_capture = own_capture
        self.stats_total = LinkStats()
        self._result = result
        self._session = self._new_session(result)
        self._lock = threading.RLock()
        self._cond = threading.Condition(self._lock)
        self._stop = threading.Event()
        self._closed = False
        """Set once close() starts (after the pumps were told to stop): commands refused."""
        self._final_next = 0  # index of the next closing packet close() has to send
        self._close_done = False  # every close step ran; a second close() returns at once
        self._closed_emitted = False
        self._read_error_logged = False
        self._reconnect_error_logged = False
        self._gave_up = False
        self._sip_count = 0
        self._returned = 0
        self._loss_epoch = 0
        self._attempt = 0
        self._next_attempt_t: float | None = None
        self._sip_cbs: list[SipCallback] = []
        self._event_cbs: list[EventCallback] = []
        self.events: deque[Event] = deque(maxlen=200)
        """The last events (oldest first)."""
        self._thread: threading.Thread | None = None
        self._safety: threading.Thread | None = None
        self._kick = threading.Event()  # wakes the safety timer (motion started, closing)
        self._safety_idle = False
        self._dispatch: _Dispatcher | None = (
            _Dispatcher(self, self.stats_total, callback_queue) if self._threaded else None
        )
        _LIVE.add(self)
        try:
            with self._lock:
                self._session.note_tx(io.bytes_out, self._clock.now())
                self._consume(result.early, self._clock.now())
            self._emit(
                [Event("connected", self._clock.now(), self._describe()), *self._fallback()]
            )
            if self._threaded:
                self._thread = threading.Thread(
                    target=self._run, name="p2dx-reader", daemon=True
                )
                self._thread.start()
                if deadman_s is not None and not isinstance(self._clock, SimClock):
                    self._safety = threading.Thread(
                        target=self._safety_run, name="p2dx-deadman", daemon=True
                    )
                    self._safety.start()
        except BaseException:
            # Never leave a half-built Robot behind (reader running, reconnecting): stop the
            # threads, send the closing packets and close the port; the caller re-raises.
            try:
                self.close()
            except BaseException:  # pragma: no cover - the original error matters more
                log.exception("cleanup after a failed Robot construction")
            raise
        self._sigterm_held = sigterm_held

    # ------------------------------------------------------------------ construction
    @classmethod
    def connect(
        cls,
        port: str | Transport,
        baud: int = 9600,
        model: str | None = None,
        clock: Clock | None = None,
        capture: str | Path | Any | None = None,
        *,
        deadman_s: float | None = 0.5,
        link_timeout_s: float = 2.0,
        reconnect: bool = True,
        reconnect_attempts: int | None = 10,
        backoff_s: tuple[float, float] = (0.5, 5.0),
        vel2: bool = False,
        preamble: bool | None = None,
        baud_sweep: bool = False,
        switch_baud: bool = True,
        tries: int = 5,
        sync_timeout_s: float = 1.0,
        reopen: Callable[[], Transport] | None = None,
        threaded: bool | None = None,
        transport_options: Mapping[str, Any] | None = None,
        dislodge: bool = True,
        callback_queue: int = 16,
        handle_sigterm: bool = True,
    ) -> Robot:
        """Open ``port``, run the handshake and return a connected Robot (motors disabled).

        Args:
            port: a port string for :func:`p2dx.transport.open_transport` (``/dev/ttyUSB0``,
                ``COM3``, ``socket://host:8101``, ``rfc2217://…``, ``mock://?profile=…``) or an open
                :class:`~p2dx.transport_base.Transport` (e.g. firmware_mock ``SimLink``).
            baud: starting line speed (bits/s).
            model: force the parameter set (``p2dx``, ``p2de``, ``p3dx``); default from SYNC2.
            clock: time source; a :class:`~p2dx.clock.SimClock` selects the single-threaded
                pump (default: real time with a reader thread).
            capture: a file path for the raw wire capture (p2dx.capture), or a writer with
                ``write(direction, data, t)``.
            deadman_s: host-side dead-man period (s); None disables.
            link_timeout_s: no SIP for this long → link lost (s).
            reconnect: reconnect automatically after a link loss (needs a port string or
                ``reopen``).
            reconnect_attempts: give up after this many failed attempts (None: never).
            backoff_s: (first, cap) delay between attempts (s), doubling each time.
            vel2: drive with VEL2 wheel speeds instead of VEL + RVEL.
            preamble: send ``WMS2\\r`` for radio modems (None: on serial links).
            baud_sweep: on serial, try the other Pioneer rates if nobody answers.
            switch_baud: allow the HOSTBAUD switch CONFIG offers (AUTOBAUD 2).
            tries, sync_timeout_s: SYNC attempts per stage and the wait for each echo (s).
            reopen: returns a fresh transport (for a Transport ``port``; also used when a
                simulator closes the link on CLOSE during recovery).
            threaded: override the pump choice (True: reader thread).
            transport_options: keyword options for a registered transport (e.g. the mock's
                ``world``, ``seed``, ``start``; p2dx.transport_registry); pyserial ignores them.
            dislodge: ARIA's no-answer steps: after two silent SYNCs, CLOSE int 1 at every
                baud (serial only); after more than 3, OPEN int 1 before each further SYNC.
            callback_queue: real-time mode: SIPs held for ``on_sip`` callbacks that fall
                behind; beyond it the oldest is dropped (``stats().callback_sips_dropped``).
            handle_sigterm: called from the main thread while SIGTERM has its default action
                (kill without cleanup), install a handler that raises ``SystemExit(143)``, so
                context managers, ``finally`` blocks and atexit stop and close the robot. An
                existing handler (the CLI's, the application's, SIG_IGN) is left alone. The
                previous handler is restored when the last open Robot closes.

        Raises:
            UnknownModel: ``model`` is not a known model (nothing is opened or sent).
            TransportError: the port cannot be opened (with a hint).
            SyncError: the handshake failed (``stage`` says where).
        """
        if model is not None:
            model_params(model)  # UnknownModel before the port is opened: no byte is sent
        clock = clock if clock is not None else MonotonicClock()
        held = _SIGTERM.acquire() if handle_sigterm else False
        try:
            return cls._connect(
                port, baud, model, clock, capture, held,
                deadman_s=deadman_s, link_timeout_s=link_timeout_s, reconnect=reconnect,
                reconnect_attempts=reconnect_attempts, backoff_s=backoff_s, vel2=vel2,
                preamble=preamble, baud_sweep=baud_sweep, switch_baud=switch_baud, tries=tries,
                sync_timeout_s=sync_timeout_s, reopen=reopen, threaded=threaded,
                transport_options=transport_options, dislodge=dislodge,
                callback_queue=callback_queue,
            )
        except BaseException:
            if held:
                _SIGTERM.release()
            raise

    @classmethod
    def _connect(
        cls,
        port: str | Transport,
        baud: int,
        model: str | None,
        clock: Clock,
        capture: str | Path | Any | None,
        sigterm_held: bool,
        *,
        deadman_s: float | None,
        link_timeout_s: float,
        reconnect: bool,
        reconnect_attempts: int | None,
        backoff_s: tuple[float, float],
        vel2: bool,
        preamble: bool | None,
        baud_sweep: bool,
        switch_baud: bool,
        tries: int,
        sync_timeout_s: float,
        reopen: Callable[[], Transport] | None,
        threaded: bool | None,
        transport_options: Mapping[str, Any] | None,
        dislodge: bool,
        callback_queue: int,
    ) -> Robot:
        if isinstance(port, str):
            port_s = port

            def opener() -> Transport:
                from p2dx.transport import open_transport

                return open_transport(port_s, baud, options=transport_options)

            transport = opener()
            reopen_fn: Callable[[], Transport] | None = reopen or opener
        else:
            transport = port
            reopen_fn = reopen
        own = False
        if capture is not None and not hasattr(capture, "write"):
            capture = _open_capture(capture, transport, baud)
            own = True
        io = LinkIO(transport, clock, capture=capture)
        hs_opts = dict(
            model=model,
            preamble=preamble,
            tries=tries,
            sync_timeout_s=sync_timeout_s,
            baud_sweep=baud_sweep,
            switch_baud=switch_baud,
            dislodge=dislodge,
        )
        try:
            # On failure (or Ctrl-C) the handshake itself sends CLOSE int 1 if it got that far.
            result = handshake(io, reopen=reopen_fn, **hs_opts)
        except BaseException:
            _safe_close(io.transport)
            if own:
                _safe_close(capture)
            raise
        try:
            return cls(
                io,
                result,
                opener=reopen_fn,
                threaded=threaded,
                deadman_s=deadman_s,
                link_timeout_s=link_timeout_s,
                reconnect=reconnect,
                reconnect_attempts=reconnect_attempts,
                backoff_s=backoff_s,
                vel2=vel2,
                handshake_options=hs_opts,
                own_capture=own,
                callback_queue=callback_queue,
                sigterm_held=sigterm_held,
            )
        except BaseException:  # the robot is open: never leave it so
            try:
                io.write_all(shutdown_packets(), final=True)
            except Exception:
                pass
            _safe_close(io.transport)
            if own:
                _safe_close(capture)
            raise

    def _new_session(self, result: HandshakeResult) -> Session:
        return Session(
            result.identity,
            result.params,
            result.config,
            self._clock.now(),
            baud=result.baud,
            stats=self.stats_total,
            **self._opts,  # type: ignore[arg-type]
        )

    def _fallback(self) -> list[Event]:
        w = self._result.model_warning
        return [Event("model_fallback", self._clock.now(), w)] if w else []

    def _describe(self) -> str:
        r = self._result
        return (
            f"{r.identity.name!r} ({r.identity.robot_class}/{r.identity.subclass}) on "
            f"{self._io.transport.description}, {r.params.name} parameters"
            + (f", {r.baud} baud" if r.baud else "")
        )

    # ------------------------------------------------------------------ context manager
    def __enter__(self) -> Robot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ properties
    @property
    def identity(self) -> Identity:
        """SYNC2 identity (name, class, subclass)."""
        return self._result.identity

    @property
    def model_warning(self) -> str | None:
        """Why the parameters in use are a fallback (the SYNC2 subclass is unknown, so p2dx
        factors are used), or None when they match the robot (or ``model=`` chose them).

        Also logged and recorded as a ``model_fallback`` event at connect and reconnect."""
        return self._result.model_warning

    @property
    def odometry_reset_pending(self) -> bool:
        """True after :meth:`reset_odometry` until a SIP shows the robot's reset counters
        (meanwhile ``state.x`` / ``state.y`` still follow the old origin)."""
        return self._session.converter.reset_pending

    @property
    def config(self) -> Config | None:
        """The CONFIG packet, or None if the robot sent none."""
        return self._session.config

    @property
    def params(self) -> ModelParams:
        """The model parameters in use."""
        return self._session.params

    @property
    def state(self) -> RobotState | None:
        """The latest state (None before the first SIP)."""
        return self._session.state

    @property
    def connected(self) -> bool:
        """True while SIPs arrive (False after a link loss until reconnected, and after close)."""
        return not self._closed and self._session.link_up

    @property
    def closed(self) -> bool:
        """True once :meth:`close` ran."""
        return self._closed

    @property
    def motors_enabled(self) -> bool:
        """True after :meth:`enable_motors`: the client's request, not the robot's report.

        ``state.motors_enabled`` is SIP FLAGS bit 0 as the robot sends it (AROS/ARCOS and
        MobileSim; unverified on P2OS, whose manuals call that word PTU: pioneer-protocol.md
        §4.2, §7)."""
        return self._session.motors_requested

    @property
    def baud(self) -> int:
        """Line speed in use (bits/s; 0 for TCP)."""
        return self._session.baud

    @property
    def description(self) -> str:
        """The port's description."""
        return self._io.transport.description

    @property
    def transport(self) -> Transport:
        """The link in use now (a reconnect may replace it): for capabilities such as
        :class:`p2dx.transport_base.SimulatedTransport`; send nothing through it directly."""
        return self._io.transport

    @property
    def threaded(self) -> bool:
        """True if a background reader thread pumps the link."""
        return self._threaded

    def stats(self) -> LinkStats:
        """A snapshot of the link counters (cumulative across reconnects)."""
        with self._lock:
            s = self._session
            f = self._io.framer.stats
            s.update_link_use(self._clock.now())
            self.stats_total.checksum_errors = self._framer_base[0] + f.checksum_errors
            self.stats_total.garbage_bytes = self._framer_base[1] + f.garbage_bytes
            self.stats_total.stale_partials = self._framer_base[2] + f.stale_partials
            return LinkStats(**self.stats_total.as_dict())  # type: ignore[arg-type]

    _framer_base = (0, 0, 0)

    # ------------------------------------------------------------------ subscriptions
    def on_sip(self, callback: SipCallback) -> Callable[[], None]:
        """Call ``callback(state)`` for SIPs as they arrive; returns an unsubscribe function.

        Real links: runs on the ``p2dx-callbacks`` thread, never in the reader, so a slow or
        hung callback cannot stall the keep-alive, the dead-man or :meth:`wait_sip`; SIPs are
        delivered in order, and if the callbacks fall more than ``callback_queue`` SIPs behind
        the oldest pending ones are dropped (``stats().callback_sips_dropped``). Simulated
        time: runs inside :meth:`wait_sip`. An exception is logged and counted
        (``stats().callback_errors``). Commands (and :meth:`wait_sip`) may be used from it.
        """
        self._sip_cbs.append(callback)
        self._start_dispatch()
        return lambda: self._sip_cbs.remove(callback) if callback in self._sip_cbs else None

    def on_event(self, callback: EventCallback) -> Callable[[], None]:
        """Call ``callback(event)`` for every :class:`~p2dx.session.Event` (same thread and
        ordering as :meth:`on_sip`; events are never dropped in favour of SIPs)."""
        self._event_cbs.append(callback)
        self._start_dispatch()
        return lambda: self._event_cbs.remove(callback) if callback in self._event_cbs else None

    def _start_dispatch(self) -> None:
        if self._dispatch is not None and not self._closed:
            self._dispatch.start()

    # ------------------------------------------------------------------ waiting
    def wait_sip(self, timeout_s: float = 1.0) -> RobotState:
        """Return the next SIP's state not yet returned (the newest if several arrived).

        Raises:
            LinkLost: the link is down (lost during the wait, or already down).
            TimeoutError: no SIP within ``timeout_s`` while the link is up.
            P2dxError: the robot is closed.
        """
        epoch = self._loss_epoch
        deadline = self._clock.now() + timeout_s
        self._touch()
        while True:
            with self._lock:
                self._check_waitable(epoch)
                if self._sip_count > self._returned and self._session.state is not None:
                    self._returned = self._sip_count
                    self._session.touch(self._clock.now())
                    return self._session.state
                left = deadline - self._clock.now()
                if left <= 0:
                    raise TimeoutError(f"no SIP within {timeout_s:.3f} s from {self.description}")
                if self._threaded:
                    self._cond.wait(left)
                    continue
            self._pump_once(min(left, self._slice))

    def wait_connected(self, timeout_s: float = 10.0) -> bool:
        """Wait until the link is up again (after a reconnect); False on timeout or give-up."""
        deadline = self._clock.now() + timeout_s
        while True:
            with self._lock:
                if self._closed or self._gave_up:
                    return False
                if self._session.link_up:
                    return True
                left = deadline - self._clock.now()
                if left <= 0:
                    return False
                if self._threaded:
                    self._cond.wait(left)
                    continue
            self._pump_once(min(left, self._slice))

    def spin(self, duration_s: float) -> None:
        """Let ``duration_s`` seconds pass while the link is serviced (pumps on a SimClock)."""
        deadline = self._clock.now() + duration_s
        while not self._closed:
            left = deadline - self._clock.now()
            if left <= 0:
                return
            if self._threaded:
                self._stop.wait(left)
            else:
                self._pump_once(min(left, self._slice))

    def _touch(self) -> None:
        with self._lock:
            if not self._closed:
                self._session.touch(self._clock.now())

    def keepalive(self) -> None:
        """Tell the dead-man the application is alive: renews a held velocity and lets a
        MOVE / HEAD / DHEAD go on for another ``deadman_s`` (sends nothing; the link's own
        keep-alive is automatic). Any command or :meth:`wait_sip` also counts for position
        commands; only :meth:`set_velocity` and this renew a held velocity.

        Raises:
            LinkLost: the link is down.  P2dxError: the robot is closed.
        """
        self._command(lambda s, t: s.keepalive(t))

    def _check_waitable(self, epoch: int) -> None:
        if self._closed:
            raise P2dxError(f"robot on {self.description} is closed")
        if self._gave_up:
            raise LinkLost(f"link to {self.description} lost and reconnection gave up")
        if self._loss_epoch != epoch or not self._session.link_up:
            raise LinkLost(
                f"link to {self.description} lost: no SIP for more than "
                f"{self._session.link_timeout_s:.1f} s"
                + (" (reconnecting; call wait_connected())" if self._reconnect else "")
            )

    # ------------------------------------------------------------------ commands (SI)
    def _command(self, fn: Callable[[Session, float], None]) -> None:
        with self._lock:
            if self._closed:
                raise P2dxError(f"robot on {self.description} is closed")
            s = self._session
            if not s.link_up:
                raise LinkLost(f"link to {self.description} is down; command not sent")
            now = self._clock.now()
            s.touch(now)
            fn(s, now)
            self._flush()
        self._kick_safety()  # motion may have started: the dead-man timer recomputes

    def enable_motors(self) -> None:
        """ENABLE 1. Never done implicitly; needed again after every reconnect."""
        self._command(lambda s, t: s.enable(True))

    def disable_motors(self) -> None:
        """ENABLE 0 (the held velocity is forgotten)."""
        self._command(lambda s, t: s.enable(False))

    def check_velocity(self, v_m_s: float, omega_rad_s: float) -> None:
        """Raise :class:`~p2dx.errors.CommandError` if ``set_velocity(v, ω)`` would be refused
        for its limits (m/s, rad/s); sends nothing and ignores whether the motors are enabled."""
        with self._lock:
            self._session.check_velocity(v_m_s, omega_rad_s)

    def _kick_safety(self) -> None:
        if self._safety_idle:
            self._kick.set()

    def set_velocity(self, v_m_s: float, omega_rad_s: float) -> None:
        """Drive at ``v_m_s`` (m/s, + forward) and ``omega_rad_s`` (rad/s, + CCW).

        Sent as VEL (mm/s) + RVEL (deg/s), or VEL2 if the robot was connected with
        ``vel2=True``. Re-sent every 500 ms while held; call it at least every ``deadman_s``
        or the dead-man stops the robot. Out-of-range values raise
        :class:`~p2dx.errors.CommandError` (never clipped).
        """
        self._command(lambda s, t: s.velocity(v_m_s, omega_rad_s, t))

    def stop(self) -> None:
        """VEL 0 + RVEL 0 (decelerate to a stop; motors stay enabled)."""
        self._command(lambda s, t: s.stop(t))

    def e_stop(self) -> None:
        """E_STOP: stop at once, overriding the deceleration limits."""
        self._command(lambda s, t: s.e_stop(t))

    def set_heading(self, theta_rad: float) -> None:
        """HEAD: turn to the absolute heading ``theta_rad`` (rad, odometry frame, CCW +).

        Dead-man: while it runs, keep calling (``wait_sip``, any command or ``keepalive``) at
        least every ``deadman_s``, or the robot is stopped (VEL 0 + RVEL 0)."""
        self._command(lambda s, t: s.heading(theta_rad))

    def turn(self, delta_rad: float) -> None:
        """DHEAD: turn by ``delta_rad`` (rad, + CCW) relative to the current heading (dead-man
        as for :meth:`set_heading`)."""
        self._command(lambda s, t: s.heading(delta_rad, relative=True))

    def move(self, distance_m: float) -> None:
        """MOVE: translate ``distance_m`` (m, + forward) at the SETV speed.

        Dead-man: the firmware completes the move on its own, so the application must keep
        calling (``wait_sip`` each cycle, any command or ``keepalive``) at least every
        ``deadman_s`` until it ends, or the robot is stopped (VEL 0 + RVEL 0)."""
        self._command(lambda s, t: s.move(distance_m))

    def set_accel(
        self, linear_m_s2: float | None = None, angular_rad_s2: float | None = None
    ) -> None:
        """SETA / SETRA (positive): acceleration limits in m/s² and rad/s²."""
        self._command(lambda s, t: s.accel(linear_m_s2, angular_rad_s2, decel=False))

    def set_decel(
        self, linear_m_s2: float | None = None, angular_rad_s2: float | None = None
    ) -> None:
        """SETA / SETRA (negative): deceleration limits in m/s² and rad/s² (give magnitudes)."""
        self._command(lambda s, t: s.accel(linear_m_s2, angular_rad_s2, decel=True))

    def set_max_speed(self, v_m_s: float | None = None, omega_rad_s: float | None = None) -> None:
        """SETV / SETRV: maximum speeds (m/s, rad/s); set_velocity is then checked against them."""
        self._command(lambda s, t: s.max_speeds(v_m_s, omega_rad_s))

    def reset_odometry(self) -> None:
        """SETO: odometry back to (0, 0, 0) on the robot and in the client.

        SIPs already on the wire still carry the old counters: the pose changes to the new
        origin at the first SIP that shows the reset (usually the next one or two;
        :attr:`odometry_reset_pending` until then), never by a spurious counter wrap."""
        self._command(lambda s, t: s.reset_odometry())

    def sonar(self, on: bool) -> None:
        """SONAR 1 / SONAR 0: all sonar on or off."""
        self._command(lambda s, t: s.sonar(on))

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
        defer = _DeferSignals()
        try:
            defer.hold()  # main thread: a SIGINT/SIGTERM now waits until the packets are out
            self._close_steps()
        finally:
            try:
                defer.release()  # ... and is delivered here (KeyboardInterrupt, SystemExit)
            finally:
                if self._close_done and self._sigterm_held:  # after the handler is back
                    self._sigterm_held = False
                    _SIGTERM.release()

    def _close_steps(self) -> None:
        # Every step is idempotent and the order is chosen so that an exception at any point
        # leaves the pumps stopped and a later close() (or atexit) able to finish the job:
        # stop and cancel first, the closing packets resume at the first one not yet sent,
        # and ``_close_done`` is set only at the very end.
        with self._lock:  # re-entrant: close() from a signal handler on this thread
            if self._close_done:
                _LIVE.discard(self)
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
        _safe_close(io.transport)
        if self._own_capture:
            _safe_close(io.capture)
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
        _LIVE.discard(self)  # last: until here atexit / a second close() finishes the job
        if interrupted is not None:
            raise interrupted

    def _send_final(self, io: LinkIO) -> BaseException | None:
        """Send the closing packets from the first one not yet sent (see :func:`_send_final`)."""
        return _send_final(io, shutdown_packets(), self)

    # ------------------------------------------------------------------ the pump
    def _safety_run(self) -> None:
        """The dead-man timer (real time): independent of the reader and of the callbacks.

        Sleeps until the dead-man is due (woken early when motion starts or on close) and then
        runs :meth:`Session.check_deadman` itself, so VEL 0 + RVEL 0 goes out on time even if
        the reader is stuck in a transport read that ignores its timeout.
        """
        while not (self._stop.is_set() or self._closed):
            try:
                wait = self._safety_step()
            except Exception:  # pragma: no cover - never let the safety timer die silently
                log.exception("dead-man timer error")
                wait = 0.05
            if wait is not None:
                self._kick.wait(wait)

    def _safety_step(self) -> float | None:
        """One check; returns how long to sleep (s), or None to check again at once."""
        self._kick.clear()
        self._safety_idle = True  # before reading the session: a later set_velocity kicks
        with self._lock:
            if self._closed:
                return None
            due = self._session.deadman_due()
            now = self._clock.now()
            if due is None:
                return 1.0  # idle: a kick (motion started) or close wakes it; 1 s backstop
            self._safety_idle = False
            if now <= due:
                return min(1.0, due - now + 0.002)
            events = self._session.check_deadman(now)
            try:
                self._flush(requeue=True)
            except (P2dxError, OSError) as exc:  # link loss: the reader handles it
                log.info("dead-man timer: could not send stop (%s)", exc)
            except Exception:  # the unsent stop stays queued: retried at the next step
                log.exception("dead-man timer: sending the stop failed; retrying")
        self._emit(events)
        return None  # recompute at once: idle again, so the next motion start kicks it

    def _run(self) -> None:
        while not (self._stop.is_set() or self._closed):
            try:
                self._pump_once(self._slice)
            except Exception:  # pragma: no cover - never let the reader die silently
                log.exception("reader thread error")
                self._stop.wait(self._slice)

    def _pump_once(self, slice_s: float) -> None:
        """Read once (≤ slice_s), decode, run timers, write; the one loop body of both pumps."""
        if self._closed:
            return
        if not self._session.link_up:
            self._reconnect_step(slice_s)
            return
        io = self._io
        states: list[RobotState] = []
        events: list[Event] = []
        try:
            b0 = io.bytes_in
            pkts = io.read(slice_s)
            lost: str | None = None
        except Cancelled:
            return
        except TransportError as exc:
            pkts, lost = [], str(exc)
        except Exception as exc:  # a transport bug is a dead link too: never ignore it
            if not self._read_error_logged:
                self._read_error_logged = True
                log.exception("read from %s failed unexpectedly", self.description)
            pkts, lost = [], f"read failed: {exc!r}"
        with self._lock:
            if self._closed:
                return
            now = self._clock.now()
            s = self._session
            s.note_rx(io.bytes_in - b0, now)
            states = self._consume(pkts, now)
            if lost is not None:
                s.link_up = False
                events.append(Event("link_lost", now, lost))
            else:
                events += s.tick(now, io.last_tx)
                try:
                    self._flush()
                except TransportError as exc:
                    s.link_up = False
                    events.append(Event("link_lost", now, str(exc)))
            if any(e.kind == "link_lost" for e in events):
                self._on_lost(now)
            if states or events:
                self._cond.notify_all()
        d = self._dispatch
        busy = d.busy if d is not None else None  # read once: the other thread replaces it
        if d is not None and busy is not None and d.stall_reported is not busy:
            since, what = busy
            now = self._clock.now()
            if now - since > CALLBACK_STALL_S:
                d.stall_reported = busy
                with self._lock:
                    self.stats_total.callback_stalls += 1
                msg = (
                    f"{what} callback running for {now - since:.1f} s; the link and "
                    "the dead-man are still serviced, SIPs for callbacks may be dropped"
                )
                log.warning("%s", msg)
                events.append(Event("callback_stalled", now, msg))
        self._emit(events, states)

    def _consume(self, pkts: list, now: float) -> list[RobotState]:
        states = self._session.on_packets(pkts, now)
        self._sip_count += len(states)
        return states

    def _flush(self, requeue: bool = False) -> None:
        s = self._session
        out = s.take_outbox()
        if not out:
            return
        io = self._io
        n0 = io.bytes_out
        i = 0
        try:
            for pkt in out:
                io.write(pkt)
                i += 1
                s.stats.commands_sent += 1
        except (P2dxError, OSError):
            raise
        except Exception:
            if requeue:  # an unexpected failure: keep what was not sent (a stop) for a retry
                s.requeue(out[i:])
            raise
        finally:
            s.note_tx(io.bytes_out - n0, self._clock.now())
            s.sent()

    def _on_lost(self, now: float) -> None:
        self._loss_epoch += 1
        s = self._session
        log.warning("link to %s lost", self.description)
        f = self._io.framer.stats
        b = self._framer_base
        self._framer_base = (
            b[0] + f.checksum_errors,
            b[1] + f.garbage_bytes,
            b[2] + f.stale_partials,
        )
        # The SIPs stopped, but commands may still get through (a one-way fault, or MobileSim,
        # whose watchdog never stops the robot): stop and close it now rather than rely on the
        # firmware watchdog. Best effort; the port is closed either way.
        try:
            self._io.write_all(s.shutdown_packets())
        except (P2dxError, OSError) as exc:
            log.info("link lost: could not send stop/close (%s)", exc)
        _safe_close(self._io.transport)
        s.motors_requested = False
        if not self._reconnect:
            self._gave_up = True
            return
        self._attempt = 0
        self._next_attempt_t = now + self._backoff[0]

    def _reconnect_step(self, slice_s: float) -> None:
        """While the link is down: wait for the next attempt time, then try once."""
        if self._gave_up or self._opener is None:
            if self._threaded:
                self._stop.wait(slice_s)
            elif isinstance(self._clock, SimClock):
                self._clock.advance(slice_s)
            return
        now = self._clock.now()
        due = self._next_attempt_t or now
        if now < due:
            wait = min(slice_s, due - now)
            if self._threaded:
                self._stop.wait(wait)
            elif isinstance(self._clock, SimClock):
                self._clock.advance(wait)
            return
        self._attempt += 1
        self._emit([Event("reconnecting", now, f"attempt {self._attempt} to {self.description}")])
        # Runs without self._lock (a handshake takes seconds); close() cancels it through the
        # LinkIO: every later handshake read/write raises Cancelled and writes never interleave.
        try:
            transport = self._opener()
            self._io.replace_transport(transport)  # closes it and raises Cancelled if closing
            self._io.event("reconnect", attempt=self._attempt)
            result = handshake(self._io, reopen=self._opener, **self._hs_opts)
        except Cancelled:
            return
        except Exception as exc:  # any failure is one failed attempt (cap and backoff hold)
            if self._closed:
                return
            if not isinstance(exc, (P2dxError, OSError)) and not self._reconnect_error_logged:
                self._reconnect_error_logged = True
                log.exception("reconnect attempt %d failed unexpectedly", self._attempt)
            _safe_close(self._io.transport)
            events = [
                Event("reconnect_failed", self._clock.now(), f"attempt {self._attempt}: {exc}")
            ]
            with self._lock:
                if self._attempts_max is not None and self._attempt >= self._attempts_max:
                    self._gave_up = True
                    events.append(
                        Event(
                            "reconnect_failed",
                            self._clock.now(),
                            f"giving up after {self._attempt} attempts",
                        )
                    )
                    self._cond.notify_all()
                else:
                    delay = min(self._backoff[1], self._backoff[0] * 2**self._attempt)
                    self._next_attempt_t = self._clock.now() + delay
            self._emit(events)
            return
        with self._lock:
            if self._closed:  # close() already sent the closing packets after our OPEN
                return
            self._result = result
            self._session = self._new_session(result)
            self._consume(result.early, self._clock.now())
            self.stats_total.reconnects += 1
            self._cond.notify_all()
        self._emit(
            [
                Event(
                    "reconnected",
                    self._clock.now(),
                    f"{self._describe()}; motors disabled until enable_motors()",
                ),
                *self._fallback(),
            ]
        )

    def _emit(self, events: list[Event], states: Sequence[RobotState] = ()) -> None:
        """Record events, then run (simulated time) or queue (real time) the callbacks:
        the events first, then the SIP states, each in order."""
        for e in events:
            self.events.append(e)
            log.info("event %s: %s", e.kind, e.detail)
        d = self._dispatch
        if d is not None:
            evs = events if self._event_cbs else []
            sts = states if self._sip_cbs else []
            if evs or sts:
                d.put(evs, sts)
            return
        for e in events:
            self._run_event_callbacks(e)
        for st in states:
            self._run_sip_callbacks(st)

    def _run_event_callbacks(self, e: Event) -> None:
        for cb in list(self._event_cbs):
            try:
                cb(e)
            except Exception:
                self.stats_total.callback_errors += 1
                log.exception("on_event callback failed (event %s)", e.kind)

    def _run_sip_callbacks(self, st: RobotState) -> None:
        for cb in list(self._sip_cbs):
            try:
                cb(st)
            except Exception:
                self.stats_total.callback_errors += 1
                log.exception("on_sip callback failed")

    def __repr__(self) -> str:
        state = "closed" if self._closed else ("connected" if self.connected else "link down")
        return f"<Robot {self.identity.name!r} on {self.description} ({state})>"


CLOSE_CALLBACK_WAIT_S = 1.0
"""How long :meth:`Robot.close` waits for a running callback before leaving it to finish."""


def _send_final(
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
    _final_next = 0


def _safe_close(obj: Any) -> None:
    if obj is None:
        return
    try:
        obj.close()
    except Exception:
        pass


def _open_capture(path: str | Path, transport: Transport, baud: int) -> Any:
    try:
        from p2dx.capture import CaptureWriter
    except ImportError as exc:
        raise TransportError("--capture needs p2dx.capture (not available in this build)") from exc
    header = {"port": transport.description, "baud": baud, "source": "p2dx.robot"}
    return CaptureWriter(str(path), header)


def connect(port: str | Transport, baud: int = 9600, **kwargs: Any) -> Robot:
    """Shorthand for :meth:`Robot.connect`."""
    return Robot.connect(port, baud, **kwargs)
