"""Streaming framer: bytes in any chunking in, checksum-verified packets out.

Hunts the ``FA FB`` header, checks the count and the checksum. After a bad checksum (or an
impossible count) it rescans from the byte after that header, so a real packet hidden inside
a corrupt candidate is still found (ARIA skips the whole candidate and loses it). A partial
packet older than ``stale_after_s`` is dropped the same way (only its header is skipped, and
the bytes after it are scanned again). Every dropped byte is counted, so at any time
``bytes_in == sum(packet sizes) + garbage_bytes + pending``. It never raises, whatever bytes
arrive.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from p2dx.protocol.frozen import frozen_builder
from p2dx.protocol.packet import Packet

_FA = 0xFA
_HEADER = b"\xfa\xfb"
_build_packet = frozen_builder(Packet)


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
    partials_at_end: int = 0
    """Partial packets dropped by :meth:`Framer.finish` (the stream ended inside them)."""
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
        self._buf = b""  # bytes not yet consumed (immutable: packets are sliced out of it)
        self._buf_offset = 0  # stream offset of self._buf[0]
        self._partial_since: float | None = None

    @property
    def pending(self) -> int:
        """Bytes held while waiting for the rest of a packet."""
        return len(self._buf)

    @property
    def offset(self) -> int:
        """Stream offset of the next byte not yet consumed (= bytes_in - pending)."""
        return self._buf_offset

    def _drop_head(self) -> None:
        # Skip this header only: a real header may sit inside the dropped candidate.
        n = 2 if self._buf.startswith(_HEADER) else 1
        self._buf = self._buf[n:]
        self._buf_offset += n
        self.stats.garbage_bytes += n
        self._partial_since = None

    def expire(self, now: float) -> list[Packet]:
        """Drop a partial packet older than the deadline (call when a read times out).

        Returns the packets found when the bytes after the dropped header are rescanned.
        """
        out: list[Packet] = []
        if (
            self.stale_after_s is not None
            and self._partial_since is not None
            and self._buf
            and now - self._partial_since > self.stale_after_s
        ):
            self.stats.stale_partials += 1
            self._drop_head()
            self._scan(out, now)
        return out

    def finish(self, now: float | None = None) -> list[Packet]:
        """End of stream: drop every partial packet, rescanning the bytes after each header.

        Afterwards nothing is pending; returns the packets found by the rescans.
        """
        out: list[Packet] = []
        while self._buf:
            self.stats.partials_at_end += 1
            self._drop_head()
            self._scan(out, now)
        return out

    def feed(self, data: bytes | bytearray | memoryview, now: float | None = None) -> list[Packet]:
        """Consume ``data``; return every complete, verified packet in stream order.

        ``now`` (s, any clock) stamps the packets and drives the stale-partial deadline.
        """
        if (
            now is not None
            and self._partial_since is not None
            and self.stale_after_s is not None
            and now - self._partial_since > self.stale_after_s
        ):
            out = self.expire(now)
        else:
            out = []
        if data:
            self.stats.bytes_in += len(data)
            # bytes, not bytearray: slicing a packet out of it is then a single copy.
            self._buf = self._buf + data if self._buf else bytes(data)
        self._scan(out, now)
        return out

    def _scan(self, out: list[Packet], now: float | None) -> None:
        buf = self._buf
        size = len(buf)
        if not size:
            return
        stats = self.stats
        find = buf.find
        base = self._buf_offset
        pos = 0
        garbage = 0
        npkts = 0
        while True:
            i = find(_HEADER, pos)
            if i < 0:
                # Keep a trailing FA: it may be the first half of a header.
                keep = size - 1 if buf[size - 1] == _FA else size
                if keep > pos:
                    garbage += keep - pos
                    pos = keep
                break
            garbage += i - pos
            pos = i
            if size - pos < 3:
                break
            n = buf[pos + 2]
            if n < 3:
                stats.bad_counts += 1
                garbage += 2
                pos += 2
                continue
            end = pos + 3 + n
            if end > size:
                break
            # checksum() inlined (§1.2): sum of the body's big-endian words = 256 * sum of
            # its high bytes + sum of its low bytes; an odd last byte is XORed in. Summing
            # byte slices avoids creating one int object per 16-bit word.
            odd = n & 1  # the body (n - 2 bytes) has the parity of n
            stop = end - 2 - odd
            c = ((sum(buf[pos + 3 : stop : 2]) << 8) + sum(buf[pos + 4 : stop : 2])) & 0xFFFF
            if odd:
                c ^= buf[stop]
            if c != (buf[end - 2] << 8 | buf[end - 1]):
                stats.checksum_errors += 1
                garbage += 2
                pos += 2
                continue
            out.append(_build_packet(buf[pos + 3], buf[pos + 4 : end - 2], base + pos, now))
            npkts += 1
            pos = end
        stats.garbage_bytes += garbage
        stats.packets += npkts
        if pos:
            self._buf = buf[pos:]
            self._buf_offset = base + pos
            # What remains (if anything) is a new candidate, first seen now.
            self._partial_since = now if pos < size else None
        elif self._partial_since is None:
            self._partial_since = now
