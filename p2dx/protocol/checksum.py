"""The 16-bit packet checksum (docs/protocol.md §1.2).

Over the bytes from the type/command byte to the last payload byte: sum big-endian byte
pairs modulo 2**16; an odd trailing byte is XORed into the low 8 bits. Sent high byte first.
"""

from __future__ import annotations

import struct

_WORDS = [struct.Struct(f">{n}H") for n in range(128)]


def checksum(body: bytes | bytearray | memoryview, start: int = 0, end: int | None = None) -> int:
    """Return the checksum of ``body[start:end]`` (type byte .. last payload byte), 0..65535.

    ``start``/``end`` let the framer check a packet in place, without copying it.
    """
    if end is None:
        end = len(body)
    n = end - start
    if n <= 0:
        return 0
    half = n >> 1
    if half < 128:
        c = sum(_WORDS[half].unpack_from(body, start)) & 0xFFFF
    else:
        c = sum(struct.unpack_from(f">{half}H", body, start)) & 0xFFFF
    if n & 1:
        c ^= body[end - 1]
    return c
