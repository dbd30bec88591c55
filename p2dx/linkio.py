"""A transport plus what every layer above it needs: clock, framer, byte counters, capture.

:class:`LinkIO` is shared by the handshake and the session so the framer's partial bytes and
the counters survive from one to the other. ``read`` on a :class:`~p2dx.clock.SimClock` whose
transport did not move time moves it by the timeout, so a deadline loop always ends.
"""

from __future__ import annotations

import logging
from collections import deque
from typing import Any

from p2dx.clock import Clock, SimClock
from p2dx.protocol.framer import Framer
from p2dx.protocol.packet import Packet
from p2dx.transport_base import Transport

wire = logging.getLogger("p2dx.wire")

HOST_TO_ROBOT = 1
ROBOT_TO_HOST = 2


def hexdump(data: bytes | bytearray) -> str:
    """``FA FB 03 ...`` style (upper-case, space-separated)."""
    return " ".join(f"{b:02X}" for b in data)


class LinkIO:
    """Byte I/O with counters; not thread-safe by itself (the session serialises writes)."""

    def __init__(
        self,
        transport: Transport,
        clock: Clock,
        framer: Framer | None = None,
        capture: Any = None,
    ) -> None:
        self.transport = transport
        self.clock = clock
        self.framer = framer or Framer(stale_after_s=0.5)
        self.capture = capture
        self.bytes_in = 0
        self.bytes_out = 0
        self.last_tx: float | None = None
        self.last_rx: float | None = None
        self.heard: deque[int] = deque(maxlen=48)
        """The last bytes received (for error messages)."""

    def write(self, data: bytes) -> None:
        """Send ``data`` now (raises TransportError / LinkClosed)."""
        now = self.clock.now()
        if wire.isEnabledFor(logging.DEBUG):
            wire.debug("tx %s", hexdump(data))
        self.transport.write(data)
        self.bytes_out += len(data)
        self.last_tx = now
        if self.capture is not None:
            self.capture.write(HOST_TO_ROBOT, data, now)

    def read(self, timeout_s: float, max_bytes: int = 4096) -> list[Packet]:
        """Read once (waiting up to ``timeout_s``) and return the complete packets."""
        t0 = self.clock.now()
        data = self.transport.read(max_bytes, timeout_s)
        now = self.clock.now()
        if not data:
            if isinstance(self.clock, SimClock) and now == t0 and timeout_s > 0:
                now = self.clock.advance(timeout_s)
            self.framer.expire(now)
            return []
        self.bytes_in += len(data)
        self.last_rx = now
        self.heard.extend(data)
        if wire.isEnabledFor(logging.DEBUG):
            wire.debug("rx %s", hexdump(data))
        if self.capture is not None:
            self.capture.write(ROBOT_TO_HOST, data, now)
        return self.framer.feed(data, now)

    def read_until(self, deadline: float, slice_s: float = 0.05) -> list[Packet]:
        """Read until the clock passes ``deadline``; return every packet received."""
        out: list[Packet] = []
        while True:
            left = deadline - self.clock.now()
            if left <= 0:
                return out
            out.extend(self.read(min(left, slice_s)))

    def next_packet(
        self, deadline: float, slice_s: float = 0.05
    ) -> tuple[Packet | None, list[Packet]]:
        """Read until a packet arrives or ``deadline``; return (first packet, the rest)."""
        while True:
            left = deadline - self.clock.now()
            if left <= 0:
                return None, []
            pkts = self.read(min(left, slice_s))
            if pkts:
                return pkts[0], pkts[1:]

    def heard_hex(self) -> str:
        """Hex of the last bytes heard, or '' if none."""
        return hexdump(bytes(self.heard))

    def replace_transport(self, transport: Transport) -> None:
        """Swap in a reopened transport (keeps counters; resets the framer's partial bytes)."""
        self.transport = transport
        self.framer = Framer(stale_after_s=self.framer.stale_after_s)
        self.heard.clear()
