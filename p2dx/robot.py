"""``Robot``: a connection to a Pioneer that keeps the link alive and the robot safe.

This module is the facade: construction, the public properties, waits, SI commands and
``close``. The rooms behind it, one job each: :mod:`p2dx.connect_options` (every connection
option, once), :mod:`p2dx.pump` (threaded and stepped pumps, dead-man timer, reconnection),
:mod:`p2dx.dispatch` (callbacks off the reader thread), :mod:`p2dx.exit_guard` (atexit, SIGTERM,
signals held while the closing packets go out). It stays over 400 lines because every public
method is here with its units and its safety contract, so the API reads in one place.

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
import math
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from p2dx.clock import Clock, MonotonicClock, SimClock
from p2dx.connect_options import ConnectOptions
from p2dx.dispatch import CALLBACK_STALL_S, Callbacks, Dispatcher, EventCallback, SipCallback
from p2dx.errors import CommandError, LinkLost, P2dxError, TransportError
from p2dx.exit_guard import LIVE, SIGTERM_EXIT, SIGTERM_GUARD, DeferSignals, safe_close, send_final
from p2dx.handshake import HandshakeResult, handshake
from p2dx.linkio import LinkIO
from p2dx.params import ModelParams, model_params
from p2dx.protocol.commands import Cmd, encode_command, encode_sim_set_pose
from p2dx.protocol.sip import Config, Identity
from p2dx.pump import LinkPump
from p2dx.session import Event, LinkStats, Session, shutdown_packets
from p2dx.simulator import simulator_name
from p2dx.state import RobotState
from p2dx.transport_base import Transport

log = logging.getLogger("p2dx.robot")

CLOSE_CALLBACK_WAIT_S = 1.0
"""How long :meth:`Robot.close` waits for a running callback before leaving it to finish."""


class Robot(LinkPump):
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
            return cls._connect(port, baud, model, clock, capture, held, o)
        except BaseException:
            if held:
                SIGTERM_GUARD.release()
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
        o: ConnectOptions,
    ) -> Robot:
        if isinstance(port, str):
            port_s = port

            def opener() -> Transport:
                from p2dx.transport import open_transport

                return open_transport(port_s, baud, options=o.transport_options)

            transport = opener()
            reopen_fn: Callable[[], Transport] | None = o.reopen or opener
        else:
            transport = port
            reopen_fn = o.reopen
        own = False
        if capture is not None and not hasattr(capture, "write"):
            capture = _open_capture(capture, transport, baud)
            own = True
        io = LinkIO(transport, clock, capture=capture)
        try:
            # On failure (or Ctrl-C) the handshake itself sends CLOSE int 1 if it got that far.
            result = handshake(io, reopen=reopen_fn, **o.handshake_kwargs(model))
        except BaseException:
            safe_close(io.transport)
            if own:
                safe_close(capture)
            raise
        try:
            return cls(io, result, opener=reopen_fn, options=o, model=model, own_capture=own,
                       sigterm_held=sigterm_held)
        except BaseException:  # the robot is open: never leave it so
            try:
                io.write_all(shutdown_packets(), final=True)
            except Exception:
                pass
            safe_close(io.transport)
            if own:
                safe_close(capture)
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
        MobileSim; unverified on P2OS, whose manuals call that word PTU: docs/protocol.md
        §4.2, §7)."""
        return self._session.motors_requested

    @property
    def baud(self) -> int:
        """Line speed in use (bits/s; 0 for TCP)."""
        return self._session.baud

    @property
    def deadman_s(self) -> float | None:
        """The dead-man period (s), None when disabled."""
        return self._session.deadman_s

    @property
    def link_timeout_s(self) -> float:
        """No SIP for this long (s) is a link loss."""
        return self._session.link_timeout_s

    @property
    def watchdog_s(self) -> float:
        """The firmware watchdog (s, from CONFIG when known; 2 s on P2OS)."""
        return self._session.watchdog_s

    @property
    def sip_cycle_s(self) -> float:
        """The SIP period (s, from CONFIG when known; 0.1 s)."""
        return self._session.sip_cycle_s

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
    def handshake_result(self) -> HandshakeResult:
        """What the last handshake learned (identity, CONFIG, baud, ``recovered``)."""
        return self._result

    @property
    def threads(self) -> tuple[threading.Thread, ...]:
        """The background threads this robot started (reader, dead-man timer, callbacks);
        empty on a :class:`~p2dx.clock.SimClock`. After :meth:`close` none is alive, except a
        callback thread still inside a hung callback."""
        d = self._dispatch
        ts = (self._thread, self._safety, d.thread if d is not None else None)
        return tuple(t for t in ts if t is not None)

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

    # ------------------------------------------------------------------ simulators only
    @property
    def simulator(self) -> str | None:
        """The simulator's name if the robot is one that obeys SIM_STAT / SIM_SET_POSE /
        SIM_RESET (MobileSim, AMRISim, the navfusion mock: :mod:`p2dx.simulator`), else None."""
        with self._lock:
            return simulator_name(self._result.identity, self._session.config)

    @property
    def sim_truth(self) -> dict[str, Any] | None:
        """The last SIMSTAT in SI (:func:`p2dx.convert.simstat_si`: ``true_pose`` [x m, y m,
        theta rad] in the simulator's map frame, ``t`` its clock time in s), or None before
        the first one (ask with :meth:`request_sim_stat`)."""
        with self._lock:
            return self._session.sim_truth

    @property
    def sim_stat_streaming(self) -> bool:
        """True after ``request_sim_stat(2)`` (a SIMSTAT before every SIP, asked again after a
        reconnection), until ``request_sim_stat(0)``."""
        return self._sim_stat_mode == 2

    def _sim(self, what: str, packet: bytes, reset: bool = False) -> None:
        if self.simulator is None:
            raise CommandError(
                f"{what} is a simulator command and {self.description} is not a simulator "
                "(its CONFIG serial is not SIM): nothing sent"
            )

        def queue(s: Session, t: float) -> None:
            s.sim_command(packet)
            if reset:
                s.converter.reset_odometry()

        self._command(queue)

    def request_sim_stat(self, mode: int = 2) -> None:
        """SIM_STAT: SIMSTAT packets (true pose) 0 = stop, 1 = one, 2 = before every SIP (asked
        again after a reconnection).

        Raises:
            CommandError: the robot is not a simulator (nothing is sent).
        """
        self._sim("SIM_STAT", encode_command(Cmd.SIM_STAT, mode))
        if mode != 1:  # SIM_STAT 1 leaves streaming as it was
            self._sim_stat_mode = mode  # repeated after a reconnection

    def sim_set_pose(self, x_m: float, y_m: float, theta_rad: float) -> None:
        """SIM_SET_POSE: move the simulated robot to (x m, y m, theta rad) in the simulator's
        map frame (sent as whole mm and degrees). Odometry is not changed (follow with
        :meth:`reset_odometry` to start it there).

        Raises:
            CommandError: the robot is not a simulator (nothing is sent).
        """
        self._sim("SIM_SET_POSE", encode_sim_set_pose(
            round(x_m * 1000.0), round(y_m * 1000.0), round(math.degrees(theta_rad))))

    def sim_reset(self) -> None:
        """SIM_RESET: the simulated robot back to its start pose (a map's home), odometry to
        (0, 0, 0) on the robot and in the client (re-origined as after SETO).

        Raises:
            CommandError: the robot is not a simulator (nothing is sent).
        """
        self._sim("SIM_RESET", encode_command(Cmd.SIM_RESET), reset=True)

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

    def __repr__(self) -> str:
        state = "closed" if self._closed else ("connected" if self.connected else "link down")
        return f"<Robot {self.identity.name!r} on {self.description} ({state})>"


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
