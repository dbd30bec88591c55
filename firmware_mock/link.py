"""Link realism: a UART that paces output to the baud rate, and fault injection.

:class:`Uart` models the robot's transmit side: bytes queued by the firmware leave at most at
``baud / 10`` bytes per second (8N1: 10 bits per byte). Its transmit buffer is bounded; a
packet that does not fit is dropped whole and counted (the firmware skips it, as a real
microcontroller with a full buffer would), so the budget is never exceeded.

:class:`Faults` is the fault-injection hook: drop, corrupt, delay packets in either
direction in a time window, or disconnect at a time. Endpoints and :class:`MockRobot` apply it.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field


class Uart:
    """Transmit pacing. ``baud`` 0 or None = unpaced (bytes leave at once: TCP simulator).

    Times are the robot's clock (s). Call :meth:`pump` with the current time to get the bytes
    whose transmission has completed.
    """

    def __init__(self, baud: int | None = 9600, buffer_bytes: int = 512) -> None:
        self.baud = int(baud or 0)
        self.buffer_bytes = buffer_bytes
        self._pending = bytearray()
        self._done = bytearray()
        self._credit = 0.0
        self._t = 0.0
        self.bytes_sent = 0
        self.packets_dropped = 0

    @property
    def rate(self) -> float:
        """Bytes per second (inf if unpaced)."""
        return self.baud / 10.0 if self.baud else math.inf

    @property
    def queued(self) -> int:
        """Bytes waiting to be transmitted."""
        return len(self._pending)

    @property
    def unread(self) -> int:
        """Bytes transmitted but not yet collected with :meth:`pump`."""
        return len(self._done)

    def set_baud(self, baud: int | None, t: float) -> None:
        """Change speed at time ``t`` (bytes already sent stay sent)."""
        self._advance(t)
        self.baud = int(baud or 0)
        self._credit = 0.0

    def write(self, data: bytes, t: float) -> bool:
        """Queue ``data`` (one packet) at time ``t``; False (dropped) if the buffer is full."""
        self._advance(t)
        if self.baud and len(self._pending) + len(data) > self.buffer_bytes:
            self.packets_dropped += 1
            return False
        if not self._pending:
            self._t = max(self._t, t)
            self._credit = 0.0
        self._pending += data
        return True

    def discard(self, t: float) -> int:
        """Drop every byte not yet collected (the connection they were for is gone)."""
        self._advance(t)
        n = len(self._pending) + len(self._done)
        self._pending.clear()
        self._done.clear()
        self._credit = 0.0
        return n

    def pump(self, t: float) -> bytes:
        """Bytes fully transmitted by time ``t`` and not yet collected."""
        if self._pending:
            self._advance(t)
        elif t > self._t:  # what _advance does with nothing to send (the common call)
            self._t = t
        if not self._done:
            return b""  # the common call: nothing finished since the last one
        out = bytes(self._done)
        self._done.clear()
        return out

    def _advance(self, t: float) -> None:
        if not self._pending:
            if t > self._t:  # max(self._t, t)
                self._t = t
            return
        if not self.baud:
            self._done += self._pending
            self.bytes_sent += len(self._pending)
            self._pending.clear()
            self._t = max(self._t, t)
            return
        if t > self._t:
            self._credit += (t - self._t) * self.rate
            self._t = t
        n = min(int(self._credit + 1e-9), len(self._pending))
        if n <= 0:
            return
        self._credit -= n
        self._done += self._pending[:n]
        del self._pending[:n]
        if not self._pending:
            self._credit = 0.0
        self.bytes_sent += n

    def time_until(self, nbytes: int) -> float:
        """Time (s, from the last pump) until ``nbytes`` more queued bytes have left."""
        nbytes = min(nbytes, len(self._pending))
        if nbytes <= 0:
            return math.inf
        if not self.baud:
            return 0.0
        # + 1 ns: at a clock of hours, one rounding of t can lose the last byte's credit
        return max(0.0, (nbytes - self._credit) / self.rate) + 1e-9

    @property
    def last_t(self) -> float:
        """Time of the last pump (s)."""
        return self._t


@dataclass
class Fault:
    """One injected fault.

    ``kind``: ``drop`` | ``corrupt`` | ``delay`` | ``disconnect``; ``direction``: ``r2c``
    (robot -> client) or ``c2r``; active from ``at_s`` for ``duration_s`` seconds (0 = only the
    first matching packet / chunk); ``delay_s`` for ``delay``; ``count`` limits how many
    packets it hits (None = all in the window).
    """

    kind: str
    at_s: float
    duration_s: float = 0.0
    direction: str = "r2c"
    delay_s: float = 0.0
    count: int | None = None
    hits: int = 0

    def active(self, t: float) -> bool:
        """True if the fault applies at time ``t``."""
        if self.count is not None and self.hits >= self.count:
            return False
        if t < self.at_s:
            return False
        if self.duration_s <= 0:
            return self.hits == 0
        return t < self.at_s + self.duration_s


@dataclass
class Faults:
    """A list of :class:`Fault` plus an optional custom hook.

    ``hook(direction, t, data) -> bytes | None`` sees every packet (r2c) / chunk (c2r) after
    the listed faults; return None to drop it.
    """

    faults: list[Fault] = field(default_factory=list)
    hook: object = None
    seed: int | None = 0

    def __post_init__(self) -> None:
        self._rng = random.Random(self.seed)

    def add(self, kind: str, at_s: float, **kw) -> Fault:
        """Add a fault (see :class:`Fault`); returns it."""
        if kind not in ("drop", "corrupt", "delay", "disconnect"):
            raise ValueError(f"unknown fault kind {kind!r}")
        f = Fault(kind, at_s, **kw)
        self.faults.append(f)
        return f

    def disconnect_due(self, t: float) -> bool:
        """True once a ``disconnect`` fault's time has come."""
        for f in self.faults:
            if f.kind == "disconnect" and t >= f.at_s and f.hits == 0:
                f.hits += 1
                return True
        return False

    def apply(self, direction: str, t: float, data: bytes) -> tuple[bytes | None, float]:
        """Return (data or None if dropped, extra delay s) for a packet/chunk at time ``t``."""
        delay = 0.0
        out: bytes | None = data
        for f in self.faults:
            if f.kind == "disconnect" or f.direction != direction or not f.active(t):
                continue
            f.hits += 1
            if f.kind == "drop":
                return None, 0.0
            if f.kind == "corrupt" and out:
                b = bytearray(out)
                i = self._rng.randrange(len(b))
                b[i] ^= 1 << self._rng.randrange(8)
                out = bytes(b)
            elif f.kind == "delay":
                delay += f.delay_s
        if self.hook is not None and out is not None:
            out = self.hook(direction, t, out)  # type: ignore[operator]
        return out, delay
