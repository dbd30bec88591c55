"""Packet framing: ``FA FB``, count, type, payload, checksum (docs/protocol.md §1.1)."""

from __future__ import annotations

from dataclasses import dataclass

from p2dx.protocol.checksum import checksum

HEADER = b"\xfa\xfb"
MAX_BODY = 253
"""Largest body (type + payload) the 1-byte count allows (count = body + 2 <= 255)."""
RECOMMENDED_MAX_PACKET = 200
"""Total packet size (header to checksum) every source accepts (docs/protocol.md §1.6)."""


@dataclass(frozen=True, slots=True)
class Packet:
    """One checksum-verified packet.

    ``type`` is the packet type (robot -> client) or command number (client -> robot),
    ``payload`` the bytes after it (checksum excluded), ``offset`` the stream byte offset of
    the ``FA`` header byte, ``t`` the caller's time when the last byte arrived (or None).
    """

    type: int
    payload: bytes
    offset: int = 0
    t: float | None = None

    @property
    def body(self) -> bytes:
        """Type byte followed by the payload: what the checksum covers."""
        return bytes((self.type,)) + self.payload

    def to_bytes(self) -> bytes:
        """The packet as it appears on the wire."""
        return frame(self.body)


def frame(body: bytes | bytearray) -> bytes:
    """Wrap ``body`` (type byte + payload) into a wire packet: header, count, body, checksum.

    Raises:
        ValueError: ``body`` is empty or longer than 253 bytes (count byte would overflow).
    """
    n = len(body)
    if n == 0:
        raise ValueError("a packet needs at least its type/command byte")
    if n > MAX_BODY:
        raise ValueError(f"packet body of {n} bytes does not fit the 1-byte count (max 253)")
    c = checksum(body)
    return HEADER + bytes((n + 2,)) + bytes(body) + bytes((c >> 8, c & 0xFF))
