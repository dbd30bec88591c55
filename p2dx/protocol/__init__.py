"""Pure codec for the Pioneer (P2OS / ARIA / MobileSim) packet protocol.

No I/O and no clock: bytes in, packets and raw-unit fields out, and back. Nothing here raises
on any byte stream read from a robot; encoders raise :class:`ValueError` for values that
cannot be encoded (never clip silently). Conversion to SI happens in :mod:`p2dx.convert`.
"""

from __future__ import annotations

from p2dx.protocol.checksum import checksum
from p2dx.protocol.commands import ArgType, Cmd, CommandPacket, encode_command, parse_command
from p2dx.protocol.framer import Framer, FramerStats
from p2dx.protocol.packet import HEADER, Packet, frame

__all__ = [
    "HEADER",
    "ArgType",
    "Cmd",
    "CommandPacket",
    "Framer",
    "FramerStats",
    "Packet",
    "checksum",
    "encode_command",
    "frame",
    "parse_command",
]
