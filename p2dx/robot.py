"""``Robot``: a connection to a Pioneer that keeps the link alive and the robot safe.

This module is the facade: construction, subscriptions and waits. The rooms behind it, one
job each: :mod:`p2dx.robot_connect` (port, capture, handshake, clean-up on failure),
:mod:`p2dx.robot_status` (the read-only properties), :mod:`p2dx.robot_commands` (SI and
simulator commands), :mod:`p2dx.robot_close` (closing), :mod:`p2dx.connect_options` (every
connection option, once), :mod:`p2dx.pump` (threaded and stepped pumps, dead-man timer,
reconnection), :mod:`p2dx.dispatch` (callbacks off the reader thread), :mod:`p2dx.exit_guard`
(atexit, SIGTERM, signals held while the closing packets go out).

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

import logging
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from p2dx.clock import Clock, MonotonicClock, SimClock
from p2dx.connect_options import ConnectOptions
from p2dx.dispatch import CALLBACK_STALL_S, Callbacks, Dispatcher, EventCallback, SipCallback
from p2dx.errors import LinkLost, P2dxError
from p2dx.exit_guard import LIVE, SIGTERM_EXIT, SIGTERM_GUARD
from p2dx.handshake import HandshakeResult
from p2dx.linkio import LinkIO
from p2dx.params import model_params
from p2dx.protocol.commands import Cmd, encode_command
from p2dx.pump import LinkPump
from p2dx.robot_close import CLOSE_CALLBACK_WAIT_S, RobotClosing
from p2dx.robot_commands import RobotCommands
from p2dx.robot_connect import open_robot
from p2dx.robot_status import RobotStatus
from p2dx.session import Event, LinkStats, Session
from p2dx.simulator import simulator_name
from p2dx.state import RobotState
from p2dx.transport_base import Transport

log = logging.getLogger("p2dx.robot")

class Robot(RobotStatus, RobotCommands, RobotClosing, LinkPump):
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
        options: ConnectOptions | None = None,
        model: str | None = None,
        own_capture: bool = False,
        sigterm_held: bool = False,
    ) -> None:
        o = options if options is not None else ConnectOptions()
        self._sigterm_held = False  # taken over at the end (connect releases it on failure)
        self._io = io
        self._clock = io.clock
        self._opener = opener
        self._threaded = (not isinstance(io.clock, SimClock)) if o.threaded is None else o.threaded
        self._opts = dict(deadman_s=o.deadman_s, link_timeout_s=o.link_timeout_s, vel2=o.vel2)
        self._reconnect = o.reconnect and opener is not None
        self._attempts_max = o.reconnect_attempts
        self._backoff = o.backoff_s
        self._hs_opts = o.handshake_kwargs(model)  # a reconnect repeats the same handshake
        self._slice = o.read_slice_s
        self._own_capture = own_capture
        self.stats_total = LinkStats()
        self._result = result
        self._sim_stat_mode = 0  # the last SIM_STAT 0 / 2 asked (a reconnection repeats it)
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
        self._callbacks = Callbacks(self.stats_total)
        self.events: deque[Event] = deque(maxlen=200)
        """The last events (oldest first)."""
        self._thread: threading.Thread | None = None
        self._safety: threading.Thread | None = None
        self._kick = threading.Event()  # wakes the safety timer (motion started, closing)
        self._safety_idle = False
        self._dispatch: Dispatcher | None = (
            Dispatcher(self._callbacks, self._clock, self.stats_total, o.callback_queue)
            if self._threaded else None
        )
        LIVE.add(self)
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
                if o.deadman_s is not None and not isinstance(self._clock, SimClock):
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
        options: ConnectOptions | None = None,
        **overrides: Any,
    ) -> Robot:
        """Open ``port``, run the handshake and return a connected Robot (motors disabled).

        Args:
            port: a port string for :func:`p2dx.transport.open_transport` (``/dev/ttyUSB0``,
                ``COM3``, ``socket://host:8101``, ``rfc2217://…``, ``mock://?profile=…``)
                or an open :class:`~p2dx.transport_base.Transport` (e.g. firmware_mock
                ``SimLink``).
            baud: starting line speed (bits/s).
            model: force the parameter set (``p2dx``, ``p2de``, ``p3dx``); None or ``"auto"``
                (the default): the SYNC2 subclass decides, as ARIA does.
            clock: time source; a :class:`~p2dx.clock.SimClock` selects the single-threaded
                pump (default: real time with a reader thread).
            capture: a file path for the raw wire capture (p2dx.capture), or a writer with
                ``write(direction, data, t)``.
            options: the connection options (:class:`~p2dx.connect_options.ConnectOptions`:
                dead-man, link timeout, reconnection, handshake, callbacks, SIGTERM).
            **overrides: any :class:`~p2dx.connect_options.ConnectOptions` field by name,
                over ``options`` (``Robot.connect(port, deadman_s=None)``).

        Raises:
            TypeError: an unknown option name (nothing is opened or sent).
            UnknownModel: ``model`` is not a known model (nothing is opened or sent).
            TransportError: the port cannot be opened (with a hint).
            SyncError: the handshake failed (``stage`` says where).
        """
        o = options if options is not None else ConnectOptions()
        if overrides:
            o = replace(o, **overrides)
        if isinstance(model, str) and model.strip().lower() == "auto":
            model = None
        if model is not None:
            model_params(model)  # UnknownModel before the port is opened: no byte is sent
        clock = clock if clock is not None else MonotonicClock()
        held = SIGTERM_GUARD.acquire() if o.handle_sigterm else False
        try:
            return open_robot(cls, port, baud, model, clock, capture, held, o)
        except BaseException:
            if held:
                SIGTERM_GUARD.release()
            raise


    def _new_session(self, result: HandshakeResult) -> Session:
        s = Session(
            result.identity,
            result.params,
            result.config,
            self._clock.now(),
            baud=result.baud,
            stats=self.stats_total,
            **self._opts,  # type: ignore[arg-type]
        )
        # a reconnection is a new simulator session: ask again for the SIMSTATs asked for
        if self._sim_stat_mode and simulator_name(result.identity, result.config):
            s.sim_command(encode_command(Cmd.SIM_STAT, self._sim_stat_mode))
        return s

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
        unsubscribe = self._callbacks.add(self._callbacks.sip, callback)
        self._start_dispatch()
        return unsubscribe

    def on_event(self, callback: EventCallback) -> Callable[[], None]:
        """Call ``callback(event)`` for every :class:`~p2dx.session.Event` (same thread and
        ordering as :meth:`on_sip`; events are never dropped in favour of SIPs)."""
        unsubscribe = self._callbacks.add(self._callbacks.event, callback)
        self._start_dispatch()
        return unsubscribe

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
            why = self._loss_reason or (
                f"no SIP for more than {self._session.link_timeout_s:.1f} s"
            )
            prefix = f"{self.description}: "
            if why.startswith(prefix):
                why = why[len(prefix):]
            raise LinkLost(
                f"link to {self.description} lost: {why}"
                + (" (reconnecting)" if self._reconnect else "")
            )

    def __repr__(self) -> str:
        state = "closed" if self._closed else ("connected" if self.connected else "link down")
        return f"<Robot {self.identity.name!r} on {self.description} ({state})>"


def connect(port: str | Transport, baud: int = 9600, **kwargs: Any) -> Robot:
    """Shorthand for :meth:`Robot.connect`."""
    return Robot.connect(port, baud, **kwargs)


__all__ = [
    "CALLBACK_STALL_S",
    "CLOSE_CALLBACK_WAIT_S",
    "SIGTERM_EXIT",
    "ConnectOptions",
    "EventCallback",
    "Robot",
    "SipCallback",
    "connect",
]
