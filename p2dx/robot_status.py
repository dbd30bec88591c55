"""What a :class:`~p2dx.robot.Robot` reports: identity, CONFIG, parameters, the latest state,
the link's settings and counters (read-only properties; units in each docstring)."""

from __future__ import annotations

import threading

from p2dx.handshake import HandshakeResult
from p2dx.params import ModelParams
from p2dx.protocol.sip import Config, Identity
from p2dx.session import LinkStats
from p2dx.state import RobotState
from p2dx.transport_base import Transport


class RobotStatus:
    """The read-only side of :class:`~p2dx.robot.Robot` (a mixin over its link state)."""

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
