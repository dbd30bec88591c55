"""The 16-bit packet checksum (pioneer-protocol.md §1.2).

Over the bytes from the type/command byte to the last payload byte: sum big-endian byte
pairs modulo 2**16; an odd trailing byte is XORed into the low 8 bits. Sent high byte first.
"""

from __future__ import annotations

import struct

_WORDS = [struct.Struct(f">{n}H") for n in range(128)]


def checksum(body: bytes | bytearray | memoryview) -> int:
    """Return the checksum of ``body`` (type byte .. last payload byte) as an int 0..65535."""
    n = len(body)
    half = n >> 1
    if half < 128:
        c = sum(_WORDS[half].unpack_from(body, 0)) & 0xFFFF
    else:
        c = sum(struct.unpack_from(f">{half}H", body, 0)) & 0xFFFF
    if n & 1:
        c ^= body[n - 1]
    return c
