"""How to connect: every option of :meth:`p2dx.robot.Robot.connect`, written once.

:class:`ConnectOptions` is a frozen dataclass: ``Robot.connect(port, deadman_s=None)`` is
``Robot.connect(port, options=ConnectOptions(deadman_s=None))``; an application that connects
several robots alike builds one and passes it around (``dataclasses.replace`` for a variant).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any

from p2dx.transport_base import Transport


@dataclass(frozen=True)
class ConnectOptions:
    """Connection options (times in s, speeds in bits/s).

    Attributes:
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
        tries: SYNC attempts per stage.
        sync_timeout_s: the wait for each SYNC echo (s).
        reopen: returns a fresh transport (for a Transport ``port``; also used when a
            simulator closes the link on CLOSE during recovery).
        threaded: override the pump choice (True: reader thread; None: real clock → thread,
            :class:`~p2dx.clock.SimClock` → stepped in the caller's waits).
        transport_options: keyword options for a registered transport (e.g. the mock's
            ``world``, ``seed``, ``start``; :mod:`p2dx.transport_registry`); pyserial
            ports ignore them.
        dislodge: ARIA's no-answer steps: after two silent SYNCs, CLOSE int 1 at every
            baud (serial only); after more than 3, OPEN int 1 before each further SYNC.
        callback_queue: real-time mode: SIPs held for ``on_sip`` callbacks that fall
            behind; beyond it the oldest is dropped (``stats().callback_sips_dropped``).
        handle_sigterm: called from the main thread while SIGTERM has its default action
            (kill without cleanup), install a handler that raises ``SystemExit(143)``, so
            context managers, ``finally`` blocks and atexit stop and close the robot. An
            existing handler (the CLI's, the application's, SIG_IGN) is left alone. The
            previous handler is restored when the last open Robot closes.
        read_slice_s: the longest single transport read of the pump (s).
    """

    deadman_s: float | None = 0.5
    link_timeout_s: float = 2.0
    reconnect: bool = True
    reconnect_attempts: int | None = 10
    backoff_s: tuple[float, float] = (0.5, 5.0)
    vel2: bool = False
    preamble: bool | None = None
    baud_sweep: bool = False
    switch_baud: bool = True
    tries: int = 5
    sync_timeout_s: float = 1.0
    reopen: Callable[[], Transport] | None = None
    threaded: bool | None = None
    transport_options: Mapping[str, Any] | None = None
    dislodge: bool = True
    callback_queue: int = 16
    handle_sigterm: bool = True
    read_slice_s: float = 0.05

    def handshake_kwargs(self, model: str | None) -> dict[str, Any]:
        """The keyword arguments of :func:`p2dx.handshake.handshake` these options imply."""
        return dict(
            model=model,
            preamble=self.preamble,
            tries=self.tries,
            sync_timeout_s=self.sync_timeout_s,
            baud_sweep=self.baud_sweep,
            switch_baud=self.switch_baud,
            dislodge=self.dislodge,
        )


OPTION_NAMES = frozenset(f.name for f in fields(ConnectOptions))
"""Every keyword :meth:`p2dx.robot.Robot.connect` accepts besides port/baud/model/clock/capture."""

__all__ = ["OPTION_NAMES", "ConnectOptions"]
