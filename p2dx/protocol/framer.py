"""Streaming framer: bytes in any chunking in, checksum-verified packets out.

Hunts the ``FA FB`` header, checks the count and the checksum. After a bad checksum (or an
impossible count) it rescans from the byte after that header, so a real packet hidden inside
a corrupt candidate is still found (ARIA skips the whole candidate and loses it). A partial
packet older than ``stale_after_s`` is dropped the same way. Every dropped byte is counted.
It never raises, whatever bytes arrive.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from p2dx.protocol.checksum import checksum
from p2dx.protocol.packet import Packet

_FA = 0xFA
_HEADER = b"\xfa\xfb"


@dataclass(slots=True)
class FramerStats:
    """Counters of everything the framer saw (bytes and events)."""

    bytes_in: int = 0
    packets: int = 0
    checksum_errors: int = 0
    bad_counts: int = 0
    """Candidates whose count byte is below 3 (no room for type + checksum)."""
    stale_partials: int = 0
    """Partial packets dropped because the rest did not arrive before the deadline."""
    garbage_bytes: int = 0
    """Bytes outside any valid packet (before headers, inside rejected candidates)."""

    def as_dict(self) -> dict[str, int]:
        """The counters as a plain dict (for JSON)."""
        return asdict(self)


class Framer:
    """Incremental packet framer (pure; time only as the caller's ``now`` argument).

    Args:
        stale_after_s: drop a partial packet whose first byte arrived more than this many
            seconds before the current ``feed``/``expire`` call (None: never).
    """

    def __init__(self, stale_after_s: float | None = None) -> None:
        self.stale_after_s = stale_after_s
        self.stats = FramerStats()
        self._buf = bytearray()
        self._buf_offset = 0  # stream offset of self._buf[0]
        self._partial_since: float | None = None

    @property
    def pending(self) -> int:
        """Bytes held while waiting for the rest of a packet."""
        return len(self._buf)

    def _discard(self, n: int) -> None:
        del self._buf[:n]
        self._buf_offset += n
        self.stats.garbage_bytes += n
        self._partial_since = None

    def expire(self, now: float) -> None:
        """Drop a partial packet older than the deadline (call when a read times out)."""
        if (
            self.stale_after_s is not None
            and self._partial_since is not None
            and now - self._partial_since > self.stale_after_s
            and self._buf
        ):
            self.stats.stale_partials += 1
            # Skip this header only: a real header may sit inside the stale bytes.
            self._discard(2 if self._buf.startswith(_HEADER) else 1)

    def feed(self, data: bytes | bytearray, now: float | None = None) -> list[Packet]:
        """Consume ``data``; return every complete, verified packet in stream order."""
        out: list[Packet] = []
        if now is not None:
            self.expire(now)
        if data:
            self.stats.bytes_in += len(data)
            self._buf += data
        self._scan(out, now)
        return out

    def _scan(self, out: list[Packet], now: float | None) -> None:
        buf = self._buf
        stats = self.stats
        while True:
            i = buf.find(_HEADER)
            if i < 0:
                # Keep a trailing FA: it may be the first half of a header.
                keep = 1 if buf and buf[-1] == _FA else 0
                if len(buf) > keep:
                    self._discard(len(buf) - keep)
                if keep:
                    self._mark_partial(now)
                return
            if i:
                self._discard(i)
            if len(buf) < 3:
                self._mark_partial(now)
                return
            n = buf[2]
            if n < 3:
                stats.bad_counts += 1
                self._discard(2)
                continue
            end = 3 + n
            if len(buf) < end:
                self._mark_partial(now)
                return
            body_end = end - 2
            if checksum(memoryview(buf)[3:body_end]) != (buf[body_end] << 8 | buf[body_end + 1]):
                stats.checksum_errors += 1
                self._discard(2)
                continue
            out.append(Packet(buf[3], bytes(buf[4:body_end]), self._buf_offset, now))
            stats.packets += 1
            del buf[:end]
            self._buf_offset += end
            self._partial_since = None

    def _mark_partial(self, now: float | None) -> None:
        if self._partial_since is None:
            self._partial_since = now
