"""The link's pumps: read, decode, run the timers, write, and reconnect after a link loss.

One loop body (:meth:`LinkPump._pump_once`), two ways to drive it:

* threaded (real clock): the ``p2dx-reader`` thread calls it in a loop (:meth:`_run`), and
  the ``p2dx-deadman`` thread enforces the dead-man on its own (:meth:`_safety_run`), so a
  transport read that ignores its timeout never leaves the robot driving;
* stepped (:class:`~p2dx.clock.SimClock`): no thread; the facade's waits call it, and a read
  with a timeout advances simulated time.

While the link is down the same body runs :meth:`_reconnect_step`: capped exponential backoff,
a fresh handshake, a fresh session, motors left disabled.

:class:`LinkPump` is the pump half of :class:`p2dx.robot.Robot` (a mixin: the facade owns the
state, the pump moves it). It reads and writes these attributes of the robot: ``_io``,
``_clock``, ``_lock``, ``_cond``, ``_stop``, ``_kick``, ``_closed``, ``_session``,
``_result``, ``_opener``, ``_reconnect``, ``_attempts_max``, ``_backoff``, ``_hs_opts``,
``_threaded``, ``_dispatch``, ``_callbacks``, ``stats_total``, ``events`` and the counters
set in ``Robot.__init__``; and calls ``_new_session``, ``_describe`` and ``_fallback``.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

from p2dx.clock import SimClock
from p2dx.dispatch import CALLBACK_STALL_S
from p2dx.errors import P2dxError, TransportError
from p2dx.exit_guard import safe_close
from p2dx.handshake import handshake
from p2dx.linkio import Cancelled
from p2dx.session import Event
from p2dx.state import RobotState

log = logging.getLogger("p2dx.robot")


class LinkPump:
    """The reader, the dead-man timer and reconnection (see the module docstring)."""

    _framer_base = (0, 0, 0)
    """Framer counters of the links before the current one (checksum, garbage, stale)."""
    _loss_reason = ""
    """Why the link was last lost (the ``link_lost`` event's sentence), for LinkLost."""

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
            lost_ev = [e for e in events if e.kind == "link_lost"] if events else None
            if lost_ev:
                self._loss_reason = lost_ev[0].detail
                self._on_lost(now)
            if (states or events) and self._threaded:
                self._cond.notify_all()  # only threaded waits wait on it (Robot.wait_*)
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
        safe_close(self._io.transport)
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
            safe_close(self._io.transport)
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
        cbs = self._callbacks
        if d is not None:
            evs = events if cbs.event else []
            sts = states if cbs.sip else []
            if evs or sts:
                d.put(evs, sts)
            return
        for e in events:
            cbs.run_event(e)
        for st in states:
            cbs.run_sip(st)
