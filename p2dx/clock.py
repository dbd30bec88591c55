"""Clocks: the only source of time for the session, the mock and the control loop.

Code that needs time takes a :class:`Clock`; tests and the fast simulator pass a
:class:`SimClock`, whose time moves only when :meth:`SimClock.advance` is called.
"""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    """Anything with a monotonic ``now()`` in seconds."""

    def now(self) -> float:
        """Return the current time in seconds (monotonic, arbitrary origin)."""
        ...


class MonotonicClock:
    """Real time: :func:`time.monotonic`."""

    def now(self) -> float:
        """Return :func:`time.monotonic` in seconds."""
        return time.monotonic()


class SimClock:
    """Simulated time that moves only when told to."""

    def __init__(self, start_s: float = 0.0) -> None:
        self._t = float(start_s)

    def now(self) -> float:
        """Return the simulated time in seconds."""
        return self._t

    def advance(self, dt_s: float) -> float:
        """Move time forward by ``dt_s`` seconds (must be >= 0); return the new time."""
        if dt_s < 0:
            raise ValueError(f"SimClock cannot go backwards (dt={dt_s} s)")
        self._t += dt_s
        return self._t

    def advance_to(self, t_s: float) -> float:
        """Move time forward to ``t_s`` (no-op if already past it); return the new time."""
        if t_s > self._t:
            self._t = t_s
        return self._t
