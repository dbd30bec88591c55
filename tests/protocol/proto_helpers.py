"""Shared helpers for the protocol tests (hex literals typed from docs/protocol.md)."""

from __future__ import annotations

from pathlib import Path

CAPTURES = Path(__file__).resolve().parent.parent / "data" / "captures"


def h(text: str) -> bytes:
    """Bytes from a hex string as the document prints it ("FA FB 03 ...")."""
    return bytes.fromhex(text)


# §6.4 A and B, exactly as printed in docs/protocol.md.
SIP_A = h(
    "FA FB 21 32 E8 03 F4 01 00 04 64 00 78 00 7D 00 00 00 00 1F 00 00 02 00 E8 03 07 88 13 00 "
    "05 80 FF 00 69 3D"
)
SIP_B = h(
    "FA FB 22 33 F0 7F 10 00 00 FE CE FF 32 00 82 01 01 00 00 01 00 00 00 00 00 00 FF FF 82 00 "
    "00 9C FF 00 00 51 03"
)
ENCODER_44 = h("FA FB 0B 90 40 E2 01 00 D6 FF FF FF 73 E9")
SYNC2_MOBILESIM_P2DE = h(
    "FA FB 1A 02 4D 6F 62 69 6C 65 53 69 6D 00 50 69 6F 6E 65 65 72 00 70 32 64 65 00 7F 45"
)
SYNC2_ROBOT_P2DX = h(
    "FA FB 16 02 52 4F 42 4F 54 00 50 69 6F 6E 65 65 72 00 70 32 64 78 00 89 52"
)
